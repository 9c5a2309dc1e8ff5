"""GA evaluations per second with 1 and 2 worker processes (target: 2 workers >= 1.8x), on the
normal-gain scenario with 3 s runs, and whether both give the same best (they must: bit-identical).

    .venv/bin/python bench/ga_workers.py
"""

from __future__ import annotations

import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from pyorchestrate.optimize.run import optimize  # noqa: E402
from pyorchestrate.study import Settings, base_parameters, study_scenario  # noqa: E402


def main() -> None:
    rates, best = {}, {}
    for workers in (1, 2):
        st = Settings(
            pop=16, gens=3, pattern_evals=0, opt_stop=3.0, gate_stop=3.0, final_stop=3.0, workers=workers
        )
        sc = study_scenario(ROOT / "scenarios" / "normal_gains.toml", base_parameters(None), st, 1, 3.0)
        sc = sc.with_algorithm(method="ga")
        out = Path(tempfile.mkdtemp(prefix=f"ga_w{workers}_"))
        t0 = time.perf_counter()
        res = optimize(sc, out / "run", progress=False, echo=lambda m: None)
        wall = time.perf_counter() - t0
        rates[workers] = res.counts["fresh"] / wall
        best[workers] = (res.f, tuple(res.x))
        print(f"{workers} worker(s): {res.counts['fresh']} evaluations in {wall:.1f} s = {rates[workers]:.1f}/s "
              f"(pool start-up included), best F {res.f:.6g}")  # fmt: skip
        shutil.rmtree(out, ignore_errors=True)
    print(
        f"2 workers / 1 worker: {rates[2] / rates[1]:.2f}x (target >= 1.8x); same best: {best[1] == best[2]}"
    )


if __name__ == "__main__":
    main()
