# One entry point per job. `make setup` is idempotent; every other target depends on it.
PY      := .venv/bin/python
VENV_OK := .venv/.installed

.PHONY: setup fmus test test-quick lint format demo reproduce bench clean install-test lowest-test

setup: $(VENV_OK)

$(VENV_OK): pyproject.toml constraints.txt
	test -x $(PY) || python3 -m venv .venv
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -c constraints.txt -e '.[dev,dask]'
	touch $@

fmus: setup
	$(PY) -m pyorchestrate build

test: fmus
	$(PY) -m pytest -q

# the inner loop: everything but the tests marked slow (and the install test)
test-quick: fmus
	$(PY) -m pytest -q -m 'not slow and not install'

lint: setup
	.venv/bin/ruff check pyorchestrate tests bench
	.venv/bin/ruff format --check pyorchestrate tests bench

format: setup
	.venv/bin/ruff format pyorchestrate tests bench
	.venv/bin/ruff check --fix pyorchestrate tests bench

demo: fmus
	$(PY) -m pyorchestrate demo --out results/demo --force

reproduce: fmus
	$(PY) -m pyorchestrate reproduce --out results/study --force

bench: fmus
	$(PY) bench/build_bench.py
	$(PY) bench/body_step.py
	$(PY) bench/run.py
	$(PY) bench/peer.py
	$(PY) bench/run_overhead.py
	$(PY) bench/ga_workers.py
	$(PY) bench/soak.py
	$(PY) bench/gait_matrix.py

# pip install the checkout into a throwaway venv and run `pyorchestrate demo` etc. from an empty folder
install-test: setup
	rm -rf build   # setuptools would ship stale modules left in build/lib by an earlier build
	$(PY) -m pytest -q -m install tests/test_install.py

# the lowest dependency versions pyproject.toml admits (constraints-lowest.txt), in .venv-lowest
LOWEST_TESTS := tests/test_ssp_system.py tests/test_resources.py tests/test_run_cli.py tests/test_cosim_fmus.py \
	tests/test_optimize_simulation.py tests/test_optimize_driver.py tests/test_report_figures.py \
	tests/test_report_strides.py tests/test_gait_runner.py tests/test_build_fmus.py tests/test_data_fourier.py \
	tests/test_units_control.py tests/test_running_layer.py
lowest-test: fmus
	rm -rf .venv-lowest && python3 -m venv .venv-lowest
	.venv-lowest/bin/python -m pip install -q -c constraints-lowest.txt '.[dev]'
	.venv-lowest/bin/python -m pytest -q -p no:cacheprovider -m 'not slow' $(LOWEST_TESTS)

clean:
	rm -rf fmus/*.fmu build-cache results
