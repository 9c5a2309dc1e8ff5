"""result.csv size and precision: the 10 s amputee run written with full repr() and with the default 7
significant digits; prints both sizes and the largest error of any column relative to its largest value.

    python bench/csv_size.py
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from pyorchestrate.cosim.observer import write_csv
from pyorchestrate.running import Simulation


def main() -> None:
    with Simulation("systems/amputee_right.ssd", record_interval=2e-3) as sim:
        r = sim.run(10.0, 1e-3)
    with tempfile.TemporaryDirectory() as tmp:
        full, short = Path(tmp) / "full.csv", Path(tmp) / "short.csv"
        write_csv(full, r.time, r.columns, r.data, digits=None)
        write_csv(short, r.time, r.columns, r.data)
        back = np.loadtxt(short, delimiter=",", skiprows=1)
        rel = np.max(np.abs(back[:, 1:] - r.data), axis=0) / (np.max(np.abs(r.data), axis=0) + 1e-300)
        print(
            f"{r.data.shape[0]} rows x {r.data.shape[1] + 1} columns: full repr {full.stat().st_size / 1e6:.2f} MB, "
            f"7 digits {short.stat().st_size / 1e6:.2f} MB; largest column error {rel.max():.2g} of its "
            f"largest value; time exact: {np.array_equal(back[:, 0], r.time)}"
        )


if __name__ == "__main__":
    main()
