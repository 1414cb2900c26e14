"""Import outside demonstrations (for example a real robot's logs) from CSV or Parquet.

One row per control step, columns (docs/importing.md)::

    demo_id, behavior, step, t, x, y, theta, u_lin, u_ang, laser_0 ... laser_19   [, context]

- ``demo_id``: integer; ``behavior``: the behaviour's name; ``context`` (optional): the PSL
  context, default the behaviour's context in ``--map`` or else the behaviour's name.
- ``step``: 0, 1, 2, ... within each demonstration; ``t``: seconds, strictly increasing.
- ``u_lin`` (m/s), ``u_ang`` (rad/s): the command issued at that step (events.py convention).
- ``laser_0..19``: the 20 sector means in metres (sector 0 is the rightmost, -135°).
- ``x, y, theta``: the pose, optional; a real robot without localisation may leave them
  empty (NaN) or drop the columns. Only Figure 4 and pose-based analyses need them.

Every problem raises :class:`psl_repro.errors.DemoError` with one line naming the file, the
row or demonstration and the column. Nothing is written here; see ``record.write_demos``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from psl_repro.errors import DemoError, plain
from psl_repro.events import N_SECTORS
from psl_repro.world.floorplan import COORD_LIMIT, FloorPlan
from psl_repro.world.kinematics import V_MAX, W_MAX
from psl_repro.demos.record import Demo

LASER_COLUMNS = tuple(f"laser_{i}" for i in range(N_SECTORS))
REQUIRED = ("demo_id", "behavior", "step", "t", "u_lin", "u_ang") + LASER_COLUMNS
POSE = ("x", "y", "theta")
OPTIONAL = POSE + ("context",)
COLUMNS = ("demo_id", "behavior", "step", "t") + POSE + ("u_lin", "u_ang") + LASER_COLUMNS
#: bounds of the numeric columns (docs/importing.md): commands within the robot's limits
#: (world/kinematics.py), ranges within what any indoor laser reports, poses within a map's
#: coordinate bounds, headings within +-THETA_LIMIT rad (unwrapped headings are fine)
INT_MAX = 2**31 - 1  # demo_id and step are INTEGER columns
LASER_LIMIT = 100.0
THETA_LIMIT = 100.0
BOUNDS = {"u_lin": (-V_MAX, V_MAX, "m/s, the robot's speed limit"),
          "u_ang": (-W_MAX, W_MAX, "rad/s, the robot's turn-rate limit"),
          "x": (-COORD_LIMIT, COORD_LIMIT, "m"), "y": (-COORD_LIMIT, COORD_LIMIT, "m"),
          "theta": (-THETA_LIMIT, THETA_LIMIT, "rad"),
          **{c: (0.0, LASER_LIMIT, "m") for c in LASER_COLUMNS}}


def read_table(path: str | Path) -> pd.DataFrame:
    p = Path(path)
    if p.is_dir():
        raise DemoError(f"{path}: is a folder; give a .csv or .parquet file")
    if not p.is_file():
        raise DemoError(f"{path}: no such file")
    suffix = p.suffix.lower()
    try:
        if suffix == ".csv":
            return pd.read_csv(p, dtype={"behavior": str, "context": str}, keep_default_na=True)
        if suffix in (".parquet", ".pq"):
            return pd.read_parquet(p)
    except Exception as exc:  # the readers raise many types; report one line
        first = str(exc).splitlines()[0] if str(exc) else exc.__class__.__name__
        raise DemoError(f"{path}: cannot read as {suffix[1:]} ({first})") from None
    raise DemoError(f"{path}: unknown file type {suffix or '(none)'!r}; use .csv or .parquet")


def _numeric(df: pd.DataFrame, col: str, path, allow_nan: bool) -> np.ndarray:
    raw = df[col]
    values = pd.to_numeric(raw, errors="coerce").to_numpy(dtype=float)
    bad = ~np.isfinite(values)
    if allow_nan:
        bad &= raw.notna().to_numpy()  # an empty cell is allowed, text or inf is not
    if bad.any():
        i = int(np.argmax(bad))
        raise DemoError(f"{path}: row {i + 1}: column {col!r}: expected a finite number, got {plain(raw.iloc[i])}")
    if col in BOUNDS:
        lo, hi, unit = BOUNDS[col]
        out = (values < lo) | (values > hi)  # NaN (an allowed empty cell) is neither
        if out.any():
            i = int(np.argmax(out))
            what = "a range cannot be negative" if col.startswith("laser_") and values[i] < 0 else \
                f"must lie within {lo:g} .. {hi:g} ({unit})"
            raise DemoError(f"{path}: row {i + 1}: column {col!r}: {what}, got {plain(values[i])}")
    return values


def _integer(df: pd.DataFrame, col: str, path) -> np.ndarray:
    v = _numeric(df, col, path, allow_nan=False)
    frac = (v != np.round(v)) | (v < 0) | (v > INT_MAX)
    if frac.any():
        i = int(np.argmax(frac))
        raise DemoError(f"{path}: row {i + 1}: column {col!r}: expected an integer in 0 .. {INT_MAX}, got {plain(df[col].iloc[i])}")
    return v.astype(np.int64)


def import_demos(path: str | Path, plan: FloorPlan | None = None) -> list[Demo]:
    """Read and validate a CSV/Parquet file of demonstrations (see the module docstring)."""
    return demos_from_table(read_table(path), path, plan)


def demos_from_table(df: pd.DataFrame, path: str | Path, plan: FloorPlan | None = None) -> list[Demo]:
    """Validate a table in the import format (the module docstring) read from ``path`` (named in
    the errors) into demonstrations; the Minari reader (``psl_repro.envs.dataset``) uses it too."""
    if len(df) == 0:
        raise DemoError(f"{path}: no rows")
    cols = [str(c) for c in df.columns]
    df.columns = cols
    missing = [c for c in REQUIRED if c not in cols]
    if missing:
        raise DemoError(f"{path}: missing column(s) {', '.join(missing)} (expected {', '.join(COLUMNS)}; "
                        "x, y, theta and context are optional)")
    unknown = [c for c in cols if c not in REQUIRED and c not in OPTIONAL]
    if unknown:
        raise DemoError(f"{path}: unexpected column {unknown[0]!r} (expected {', '.join(COLUMNS)}, context)")

    if Path(path).suffix.lower() != ".csv":  # a typed file: numbers must be stored as numbers
        for c in [c for c in REQUIRED if c != "behavior"] + [c for c in POSE if c in cols]:
            col = df[c]
            if not (pd.api.types.is_numeric_dtype(col) and not pd.api.types.is_bool_dtype(col)) and col.notna().any():
                kind = "text" if pd.api.types.is_string_dtype(col) or pd.api.types.is_object_dtype(col) else col.dtype
                raise DemoError(f"{path}: column {c!r}: holds {kind} values, not numbers "
                                f"(row {int(np.argmax(col.notna().to_numpy())) + 1}: {plain(col[col.notna()].iloc[0])})")
    demo_id = _integer(df, "demo_id", path)
    step = _integer(df, "step", path)
    t = _numeric(df, "t", path, allow_nan=False)
    u_lin = _numeric(df, "u_lin", path, allow_nan=False)
    u_ang = _numeric(df, "u_ang", path, allow_nan=False)
    laser = np.column_stack([_numeric(df, c, path, allow_nan=False) for c in LASER_COLUMNS])
    pose = {c: (_numeric(df, c, path, allow_nan=True) if c in cols else np.full(len(df), np.nan)) for c in POSE}
    behavior = df["behavior"]
    empty = behavior.isna() | (behavior.astype(str).str.strip() == "")
    if empty.any():
        raise DemoError(f"{path}: row {int(np.argmax(empty.to_numpy())) + 1}: column 'behavior' is empty")
    behavior = behavior.astype(str).to_numpy()
    context = df["context"].astype(object).where(df["context"].notna(), None).to_numpy() \
        if "context" in cols else np.full(len(df), None, dtype=object)
    blank = np.array([c is not None and not str(c).strip() for c in context], dtype=bool)
    if blank.any():  # (a CSV's empty cell is no context; an empty string names none either)
        raise DemoError(f"{path}: row {int(np.argmax(blank)) + 1}: column 'context' is an empty string; "
                        "leave it null for the behaviour's own context")

    order = np.lexsort((step, demo_id))
    demos = []
    ids, starts = np.unique(demo_id[order], return_index=True)
    bounds = list(starts) + [len(order)]
    for k, did in enumerate(ids):
        rows = order[bounds[k]:bounds[k + 1]]
        where = f"{path}: demo {did}"
        if len(rows) < 2:
            raise DemoError(f"{where}: needs at least 2 steps, has {len(rows)}")
        st = step[rows]
        if not np.array_equal(st, np.arange(len(rows))):
            bad = int(np.argmax(st != np.arange(len(rows))))
            raise DemoError(f"{where}: column 'step' must run 0, 1, 2, ... without gaps or repeats "
                            f"(step {bad} is {st[bad]})")
        tt = t[rows]
        if (np.diff(tt) <= 0).any():
            bad = int(np.argmax(np.diff(tt) <= 0)) + 1
            raise DemoError(f"{where}: column 't' must increase (step {bad}: {plain(tt[bad])} after {plain(tt[bad - 1])})")
        names = set(behavior[rows])
        if len(names) != 1:
            raise DemoError(f"{where}: column 'behavior' changes within the demonstration ({', '.join(sorted(names))})")
        name = names.pop()
        ctx_values = {c for c in context[rows] if c is not None}
        if len(ctx_values) > 1:
            raise DemoError(f"{where}: column 'context' changes within the demonstration")
        if plan is not None:
            if name not in plan.behavior_names:
                raise DemoError(f"{where}: behavior {name!r} is not in map {plan.name!r} "
                                f"(behaviors: {', '.join(plan.behavior_names)})")
            ctx = ctx_values.pop() if ctx_values else plan.behavior(name).context
        else:
            ctx = ctx_values.pop() if ctx_values else name
        demos.append(Demo(
            demo_id=int(did), behavior=name, context=str(ctx), seed=None, verified=None,
            duration_s=float(tt[-1] - tt[0]), step=st.astype(np.int64), t=tt,
            x=pose["x"][rows], y=pose["y"][rows], theta=pose["theta"][rows],
            u_lin=u_lin[rows], u_ang=u_ang[rows],
            laser=laser[rows].astype(np.float32).astype(float),
            map_id=plan.map_id if plan is not None else None, origin="imported"))
    return demos


def export_demos(demos, path: str | Path) -> Path:
    """Write demonstrations in the import format (CSV or Parquet by suffix)."""
    frames = []
    for d in demos:
        f = pd.DataFrame({"demo_id": d.demo_id, "behavior": d.behavior, "step": d.step, "t": d.t,
                          "x": d.x, "y": d.y, "theta": d.theta, "u_lin": d.u_lin, "u_ang": d.u_ang})
        for i in range(N_SECTORS):
            f[f"laser_{i}"] = d.laser[:, i]
        frames.append(f)
    out = pd.concat(frames, ignore_index=True)
    p = Path(path)
    if p.suffix.lower() == ".csv":
        out.to_csv(p, index=False)
    elif p.suffix.lower() in (".parquet", ".pq"):
        out.to_parquet(p, index=False)
    else:
        raise DemoError(f"{path}: unknown file type {p.suffix!r}; use .csv or .parquet")
    return p
