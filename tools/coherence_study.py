"""The covert-coherence study's table and figure (issue 37, docs/coherence.md), from the sweeps'
point logs and the paper profile's logs:

    python tools/coherence_study.py --runs runs --paper /work/shared-runs/psl-seed{0,1,2}/log.duckdb \
        --out docs/coherence

``--runs`` takes several folders; where the same point (factor and point id) lies in more than one,
the folder named last wins (a sweep folder holds one grid, so a factor's later points lie in another folder).

A sweep folder ``runs/coh-<factor>/points/<point id>/log.duckdb`` is one point at one seed; the
point is the point id without its seed (and without ``verify_runs``). Each log's numbers come from
analysis/coherence.py (``point_row``) and analysis/distortions.py (the bed → elevator skip); they
are cached in ``OUT/rows.json`` by log path and size, so a rerun reads only new logs. Writes
``OUT/table.md`` (mean over seeds with a 95 % cluster-bootstrap interval over seeds, the seed as
the unit, analysis/metrics.cluster_mean_ci with a Generator of psl_repro/seeding.bootstrap_rng) and
``OUT/coherence.png``.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

#: the columns of the study table: (row key, header, kind)
COLUMNS = [
    ("overt correct", "overt correct %", "pct"),
    ("covert place correct", "covert place %", "pct"),
    ("covert path correct", "covert path %", "pct"),
    ("covert aligned correct", "covert aligned % (ours)", "pct"),
    ("covert jumps", "jumps > 2 m", "n"),
    ("covert jumps > 0.5 m", "jumps > 0.5 m", "n"),
    ("storage: start room share", "start room % storage", "pct"),
    ("bed: start room share", "bed", "pct"),
    ("bathroom: start room share", "bathroom", "pct"),
    ("storage: alias in room", "e_1 matches in storage %", "pct"),
    ("storage: matching start", "matching 0-2 s, storage", "n"),
    ("storage: exit place s", "storage: place leaves s", "s"),
    ("storage-tv overt path s", "storage → TV exit overt s", "s"),
    ("storage-tv covert path s", "covert path s", "s"),
    ("storage-tv covert place s", "covert place s", "s"),
    ("abbreviation covert", "bed → elevator skip covert %", "pct"),
    ("abbreviation overt", "overt %", "pct"),
]


def log_row(path: Path, repetitions: int | None = None) -> dict:
    from analysis import coherence, distortions
    from psl_repro import eventlog

    con = eventlog.open_log(path, read_only=True)
    try:
        c = coherence.compute(con, repetitions=repetitions)
        row = coherence.point_row(c)
        ab = distortions.abbreviation(con)
        if ab.get("available"):
            r = ab["runs"]
            if repetitions is not None:
                keep = set(con.execute("SELECT trial_id FROM trials WHERE repetition < ?", [repetitions]).fetchnumpy()["trial_id"])
                r = r[r["trial_id"].isin(keep)]
            for m in ("covert", "overt"):
                s = r.loc[r["mode"] == m, "skip_s"]
                row[f"abbreviation {m}"] = float(s.notna().mean()) if len(s) else np.nan
        seed = con.execute("SELECT value FROM meta WHERE key = 'config_json'").fetchone()
        row["seed"] = json.loads(seed[0])["seed"] if seed else None
    finally:
        con.close()
    return {k: (None if isinstance(v, float) and not np.isfinite(v) else (bool(v) if isinstance(v, (bool, np.bool_)) else v))
            for k, v in row.items()}


def point_of(factor: str, point_id: str) -> tuple[str, int]:
    """(point label, seed) of a sweep point id such as ``seed=1,demo_standing=2.5,verify_runs=0,covert_end=steps``."""
    kv = dict(p.split("=", 1) for p in point_id.split(","))
    seed = int(kv.pop("seed"))
    kv.pop("verify_runs", None)
    label = ", ".join(f"{k} = {v}" for k, v in sorted(kv.items()))
    return (f"{factor}: {label}" if label else factor), seed


def collect(runs: list[Path], paper: list[Path], cache: Path) -> pd.DataFrame:
    rows = json.loads(cache.read_text()) if cache.is_file() else {}
    todo = [("paper profile", i, Path(p), None) for i, p in enumerate(paper)]
    todo += [("paper profile, first 10 repetitions", i, Path(p), 10) for i, p in enumerate(paper)]
    found: dict[tuple[str, str], Path] = {}  # (factor, point id) -> log; a later folder wins
    for folder in runs:
        for d in sorted(folder.glob("coh-*")):
            for p in sorted((d / "points").glob("*/log.duckdb")):
                if not (p.parent / "run.txt").is_file() or "done in" not in (p.parent / "run.txt").read_text():
                    continue  # unfinished point
                found[(d.name[len("coh-"):], p.parent.name)] = p
    for (factor, point_id), p in sorted(found.items()):
        label, seed = point_of(factor, point_id)
        todo.append((label, seed, p, None))
    out = []
    for label, seed, p, reps in todo:
        key = f"{p.resolve()}:{p.stat().st_size}:{reps}"
        if key not in rows:
            print(f"reading {p}", file=sys.stderr, flush=True)
            rows[key] = log_row(p, reps)
            cache.write_text(json.dumps(rows, indent=0))
        out.append({"point": label, "seed": rows[key].get("seed", seed), **rows[key]})
    return pd.DataFrame(out)


def _fmt(v, kind):
    if v is None or not np.isfinite(v):
        return "–"
    return f"{100 * v:.0f}" if kind == "pct" else (f"{v:.1f}" if kind == "s" else f"{v:.0f}" if v >= 10 else f"{v:.1f}")


def table(df: pd.DataFrame) -> pd.DataFrame:
    from analysis import metrics
    from psl_repro.seeding import bootstrap_rng

    rows = []
    for point, g in df.groupby("point", sort=False):
        r = {"point": point, "seeds": ", ".join(str(int(s)) for s in sorted(g["seed"]))}
        for key, head, kind in COLUMNS:
            vals = pd.to_numeric(g.get(key), errors="coerce").to_numpy(float) if key in g else np.full(len(g), np.nan)
            e, lo, hi = metrics.cluster_mean_ci(vals, bootstrap_rng(0, f"coherence/{point}/{key}"))
            r[head] = _fmt(e, kind) + ("" if not np.isfinite(lo) else f" [{_fmt(lo, kind)}, {_fmt(hi, kind)}]")
        ratio = (pd.to_numeric(g["storage-tv covert path s"], errors="coerce")
                 / pd.to_numeric(g["storage-tv overt path s"], errors="coerce"))
        r["covert/overt exit (path) per seed"] = " / ".join("–" if not np.isfinite(x) else f"{x:.2f}" for x in ratio)
        r["prolongation (≥ 2×) at seeds"] = f"{int(g['storage-tv prolongation'].fillna(False).astype(bool).sum())} of {len(g)}"
        rows.append(r)
    return pd.DataFrame(rows)


START_COLUMNS = [("start room share", "start room % (first 10 places)", "pct"),
                 ("exit place s", "imagined place leaves s", "s"),
                 ("alias in room", "e_1 matches in the room %", "pct"),
                 ("alias matches", "e_1 matches", "n"),
                 ("matching start", "matching 0-2 s", "n")]


def start_table(df: pd.DataFrame) -> pd.DataFrame:
    """Per point and start: the covert runs' start coherence (mean over seeds, 95 % seed interval)."""
    from analysis import metrics
    from psl_repro.seeding import bootstrap_rng

    rows = []
    for point, g in df.groupby("point", sort=False):
        for start in ("storage", "bed", "bathroom"):
            r = {"point": point, "start": start}
            for key, head, kind in START_COLUMNS:
                col = f"{start}: {key}"
                vals = pd.to_numeric(g[col], errors="coerce").to_numpy(float) if col in g else np.full(len(g), np.nan)
                e, lo, hi = metrics.cluster_mean_ci(vals, bootstrap_rng(0, f"coherence/{point}/{col}"))
                r[head] = _fmt(e, kind) + ("" if not np.isfinite(lo) else f" [{_fmt(lo, kind)}, {_fmt(hi, kind)}]")
            rows.append(r)
    return pd.DataFrame(rows)


def md(t: pd.DataFrame) -> str:
    cols = list(t.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(str(v) for v in r) + " |" for r in t.itertuples(index=False)]
    return "\n".join(lines) + "\n"


def figure(df: pd.DataFrame, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [("storage: start room share", "covert start-room share, storage (first 10 places)", 100),
              ("covert jumps", "covert jumps > 2 m per run (median)", 1),
              ("covert aligned correct", "covert aligned correct % (ours)", 100),
              ("exit ratio", "storage → TV exit, covert / overt (path)", 1)]
    df = df.assign(**{"exit ratio": pd.to_numeric(df["storage-tv covert path s"], errors="coerce")
                      / pd.to_numeric(df["storage-tv overt path s"], errors="coerce")})
    points = list(dict.fromkeys(df["point"]))
    short = [p.replace("repetitions = 10, ", "").replace(", repetitions = 10", "").replace(": repetitions = 10", "")
             for p in points]
    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 0.32 * len(points) + 1.8), sharey=True)
    y = np.arange(len(points))
    for ax, (key, title, scale) in zip(axes, panels):
        for i, p in enumerate(points):
            v = pd.to_numeric(df.loc[df["point"] == p, key], errors="coerce").to_numpy(float) * scale
            v = v[np.isfinite(v)]
            if len(v):
                ax.plot([v.min(), v.max()], [i, i], color="#999999", lw=2)
                ax.plot(v, np.full(len(v), i), "o", color="#dd8452", ms=4)
                ax.plot([v.mean()], [i], "|", color="k", ms=10)
        if key == "exit ratio":
            ax.axvline(2.0, color="#c44e52", ls="--", lw=1)
            ax.axvline(17.5 / 4.0, color="#55a868", ls=":", lw=1)
        ax.set_title(title, fontsize=9)
        ax.grid(axis="x", alpha=0.3)
    axes[0].set_yticks(y, short, fontsize=7)
    axes[0].invert_yaxis()
    fig.suptitle("Covert coherence over the study's points: seeds (dots), their range and mean (bar); "
                 "exit ratio: red 2× (prolongation), green the paper's 17.5 / 4.0", fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description="the covert-coherence study's table and figure (docs/coherence.md)")
    p.add_argument("--runs", type=Path, nargs="+", default=[ROOT / "runs"],
                   help="folders holding the sweeps coh-<factor>/ (default: runs); a later folder wins on the same point")
    p.add_argument("--paper", type=Path, nargs="*", default=[])
    p.add_argument("--out", type=Path, default=ROOT / "docs" / "coherence")
    args = p.parse_args(argv)
    for f in [*args.runs, *args.paper]:
        if not f.exists():
            print(f"{f}: no such file or folder", file=sys.stderr)
            return 2
    args.out.mkdir(parents=True, exist_ok=True)
    df = collect(args.runs, args.paper, args.out / "rows.json")
    t = table(df)
    (args.out / "table.md").write_text(md(t))
    (args.out / "starts.md").write_text(md(start_table(df)))
    df.to_csv(args.out / "per-seed.csv", index=False)
    figure(df, args.out / "coherence.png")
    print(md(t))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
