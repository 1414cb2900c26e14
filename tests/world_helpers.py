"""Shared helpers of the test modules (the session fixtures are in conftest.py; test modules do not import each other)."""

from __future__ import annotations

import duckdb
import numpy as np
import pandas as pd

from psl_repro.demos.importer import export_demos
from psl_repro.world.floorplan import load_map_from_source

# A 10 m x 10 m room centred on the origin with one behaviour; tests add walls/furniture.
ROOM = """
[[walls]]
points = [[-5, -5], [5, -5], [5, 5], [-5, 5]]
closed = true
{extra}
[areas.a]
x = {ax}
y = {ay}
[areas.b]
x = {bx}
y = {by}
[behaviors.B]
start = "a"
goal = "b"
"""


def room_plan(extra: str = "", a=(0.0, 0.0), b=(1.0, 1.0)):
    """The 10 m room plus ``extra`` TOML (more [[walls]] or [[furniture]])."""
    text = ROOM.format(extra=extra, ax=a[0], ay=a[1], bx=b[0], by=b[1])
    return load_map_from_source(text, "room.toml")


def wall(x0, y0, x1, y1) -> str:
    return f"\n[[walls]]\npoints = [[{x0}, {y0}], [{x1}, {y1}]]\n"


def arrays_equal(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


# A small valid floor plan (tests/test_floorplan.py, test_rooms.py, test_failure.py).
GOOD = """
name = "flat"
goal_radius = 0.7

[[walls]]
points = [[0, 0], [10, 0], [10, 6], [0, 6]]
closed = true

[[walls]]
points = [[5, 0], [5, 2.5]]

[[walls]]
points = [[5, 3.5], [5, 6]]

[[furniture]]
name = "bed"
rect = [0.2, 4.0, 2.0, 5.8]

[areas.bed]
label = 3
x = 2.5
y = 3.0
heading_deg = 0

[areas.tv]
label = 4
x = 8.0
y = 3.0

[behaviors.ToTV]
start = "bed"
goal = "tv"
route = [[4.0, 3.0], [6.0, 3.0]]
"""


def bad_csv(tmp_path, default_demos, edit):
    df = pd.read_csv(export_demos(default_demos[:1], tmp_path / "ok.csv"))
    df = edit(df)
    p = tmp_path / "bad.csv"
    df.to_csv(p, index=False)
    return p


# ---- comparing two run logs (tests/test_experiment_e2e.py, test_sweep.py)
WALL_CLOCK = {"wall_seconds"}


def same_column(a, b, name) -> None:
    """Exact equality of two fetched columns (NaN and NULL equal to themselves)."""
    if name == "laser":
        np.testing.assert_array_equal(np.stack(a.to_numpy()), np.stack(b.to_numpy()))
    else:
        pd.testing.assert_series_equal(a, b, check_exact=True, check_names=False)


def connect(path):
    return duckdb.connect(str(path), read_only=True)


def table(con, sql):
    return con.execute(sql).df()


def compare_runs(a, b, tables=("trials", "trial_events", "context_signals")):
    ca, cb = connect(a), connect(b)
    try:
        for name in tables:
            cols = [c for c in ca.execute(f"SELECT * FROM {name} LIMIT 0").df().columns if c not in WALL_CLOCK]
            key = "trial_id, step, context" if name == "context_signals" else ("trial_id, step" if name == "trial_events" else "trial_id")
            sel = ", ".join(f'"{c}"' for c in cols)
            da = ca.execute(f"SELECT {sel} FROM {name} ORDER BY {key}").df()
            db = cb.execute(f"SELECT {sel} FROM {name} ORDER BY {key}").df()
            assert len(da) == len(db) > 0, name
            for c in cols:
                same_column(da[c], db[c], c)
    finally:
        ca.close()
        cb.close()
