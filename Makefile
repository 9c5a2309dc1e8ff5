# One entry point per job. `make setup` is idempotent; every other target depends on it.
PY      := .venv/bin/python
VENV_OK := .venv/.installed

.PHONY: setup fmus test lint format demo reproduce bench clean install-test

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

lint: setup
	.venv/bin/ruff check pyorchestrate tests bench
	.venv/bin/ruff format --check pyorchestrate tests bench

format: setup
	.venv/bin/ruff format pyorchestrate tests bench
	.venv/bin/ruff check --fix pyorchestrate tests bench

demo: fmus
	$(PY) -m pyorchestrate demo --out results/demo

reproduce: fmus
	$(PY) -m pyorchestrate reproduce --out results/study --force

bench: fmus
	$(PY) bench/build_bench.py
	$(PY) bench/run.py
	$(PY) bench/ga_workers.py

# pip install the checkout into a throwaway venv and run `pyorchestrate demo` etc. from an empty folder
install-test: setup
	$(PY) -m pytest -q -m install tests/test_install.py

clean:
	rm -rf fmus/*.fmu build-cache results
