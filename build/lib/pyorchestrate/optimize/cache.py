"""Evaluation cache: sha256(parameter vector bytes + task fingerprint) -> result, kept in a sqlite file.

The task fingerprint covers the FMU files' hashes and the scenario's evaluation hash, so a rebuilt FMU or
an edited scenario never reuses stale results. Values are stored as IEEE doubles, so a cache hit returns
the bit-identical objective value; that is what lets a resumed pattern search replay its past exactly.
Timeouts are not cached (they depend on machine load); crashes and errors are (they depend on x).
"""

from __future__ import annotations

import hashlib
import json
import math
import sqlite3
from pathlib import Path

import numpy as np

from pyorchestrate.optimize.runners import EvalResult

_SCHEMA = """
CREATE TABLE IF NOT EXISTS evaluations (
    key TEXT PRIMARY KEY,
    f REAL,
    status TEXT NOT NULL,
    info TEXT NOT NULL,
    seconds REAL NOT NULL,
    x TEXT NOT NULL
)
"""


def cache_key(x: np.ndarray, fingerprint: str) -> str:
    """sha256 hex of x as little-endian float64 bytes followed by the task fingerprint."""
    xb = np.ascontiguousarray(np.asarray(x, dtype="<f8").ravel()).tobytes()
    return hashlib.sha256(xb + fingerprint.encode()).hexdigest()


class EvaluationCache:
    """A persistent (sqlite file) or in-memory (path=None) map from cache keys to EvalResults."""

    CACHED_STATUSES = ("ok", "error", "crash", "nonfinite")

    def __init__(self, path: str | Path | None = None) -> None:
        self.path = Path(path) if path is not None else None
        self._db = sqlite3.connect(str(self.path) if self.path else ":memory:")
        # WAL + synchronous=NORMAL: a killed process never loses a committed row, and a commit costs no fsync
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA synchronous=NORMAL")
        self._db.execute(_SCHEMA)
        self._db.commit()
        self.hits = 0
        self.misses = 0

    def get(self, key: str) -> EvalResult | None:
        """The stored result for a key, marked `cached=True`, or None."""
        row = self._db.execute(
            "SELECT f, status, info, seconds FROM evaluations WHERE key = ?", (key,)
        ).fetchone()
        if row is None:
            self.misses += 1
            return None
        self.hits += 1
        return EvalResult(
            f=math.nan if row[0] is None else float(row[0]),
            info=json.loads(row[2]),
            status=row[1],
            seconds=row[3],
            cached=True,
        )

    def put_many(self, items: list[tuple[str, np.ndarray, EvalResult]]) -> None:
        """Store results (one transaction); statuses not worth caching are skipped."""
        rows = [
            (
                key,
                None if math.isnan(r.f) else r.f,
                r.status,
                json.dumps(r.info, allow_nan=True),
                r.seconds,
                json.dumps([float(v) for v in x]),
            )
            for key, x, r in items
            if r.status in self.CACHED_STATUSES and not r.cached
        ]
        if rows:
            self._db.executemany("INSERT OR REPLACE INTO evaluations VALUES (?, ?, ?, ?, ?, ?)", rows)
            self._db.commit()

    def __len__(self) -> int:
        return int(self._db.execute("SELECT COUNT(*) FROM evaluations").fetchone()[0])

    def close(self) -> None:
        self._db.close()
