"""Comparison (not a figure of the paper; as Figure 5B): per learner, the dead-reckoned paths of
every covert run of one condition over the floor plan (docs/baselines.md, "Covert reenactment").
One log per learner (a panel each, in the order given); the goal circle is drawn thick; a path
ends with a dot, green when its run is correct by the sensory place (analysis/reenactment.py).

    python paper_figures/cmp_learner_covert_paths.py --db PSL_LOG KNN_LOG GRU_LOG \\
        --condition bed-kitchen --out DIR
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

if __name__ == "__main__" and not __package__:  # run as a script: import this checkout
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from analysis import data, reenactment  # noqa: E402
from paper_figures import common, style  # noqa: E402
from paper_figures.fig04_environment import draw_plan  # noqa: E402
from psl_repro.errors import UsageError  # noqa: E402
from psl_repro.outcomes import Outcome  # noqa: E402

FILENAME = "cmp_learner_covert_paths.png"
CONDITION = "bed-kitchen"


def frames(con, condition: str) -> dict:
    """The plan, the learner and seed, and the condition's covert runs: per run its steps and
    whether the sensory place judged it correct."""
    tr = data.trials(con)
    sel = tr[(tr["mode"] == "covert") & (tr["condition"] == condition)]
    if not len(sel):
        raise UsageError(f"--condition {condition}: the log holds no covert runs of it "
                         f"(conditions: {', '.join(sorted(set(tr['condition'])))})")
    plan = data.plan_from_log(con)
    runs = reenactment.covert_runs(con, plan, condition)
    ok = set(runs.loc[runs["sensory_place_outcome"] == Outcome.CORRECT, "trial_id"])
    facts = data.run_facts(con)
    return {"plan": plan, "learner": facts.get("learner"), "seed": facts.get("seed"), "goal": sel["goal_area"].iloc[0],
            "steps": data.steps(con, sel["trial_id"].tolist()), "correct_ids": ok, "n": len(sel)}


def render(panels: list[dict], condition: str, out_dir) -> Path:
    with style.context():
        fig = style.figure(4.6 * len(panels), 4.8)
        axes = fig.subplots(1, len(panels), squeeze=False)[0]
        for ax, f in zip(axes, panels):
            plan = f["plan"]
            draw_plan(ax, plan, area_names=False)
            common.map_axes(ax, plan, pad=0.5)
            gx, gy, gr = plan.goal_circle(f["goal"])
            from matplotlib.patches import Circle

            ax.add_patch(Circle((gx, gy), gr, fill=False, lw=2.0, ec="#1b7837", zorder=8))
            for tid, g in f["steps"].groupby("trial_id", sort=True):
                good = tid in f["correct_ids"]
                ax.plot(g["x"], g["y"], lw=0.8, alpha=0.75, color="#1b7837" if good else "#b2182b", zorder=6)
                ax.plot(g["x"].iloc[-1], g["y"].iloc[-1], "o", ms=2.5, color="#1b7837" if good else "#b2182b", zorder=7)
            ax.set_title(f"{f['learner']} (seed {f['seed']}): {f['n']} covert runs,\n"
                         f"{len(f['correct_ids'])} correct by the sensory place")
        fig.suptitle(f"Dead-reckoned covert paths, {condition} (green: correct by the sensory place)")
        return style.save(fig, Path(out_dir) / FILENAME)


def draw(db_paths, out_dir, condition: str = CONDITION) -> Path:
    panels = []
    for p in db_paths:
        with common.connection(p) as con:
            panels.append(frames(con, condition))
    return render(panels, condition, out_dir)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--db", nargs="+", required=True, help="one log.duckdb per learner")
    p.add_argument("--condition", default=CONDITION, help=f"start-goal (default {CONDITION})")
    p.add_argument("--out", required=True, help="folder for the PNG")
    args = p.parse_args(argv)
    try:
        print(draw(args.db, args.out, args.condition))
    except UsageError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
