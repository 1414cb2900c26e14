"""Figure 8: examples of covert runs that failed or reached another goal, judged by the
imagined place (the judgement closest to the paper's); each with its dead-reckoned path
(line) and its imagined-place track (points).

    python paper_figures/fig08_covert_failures.py --db DIR/log.duckdb --out DIR/figures
"""

from __future__ import annotations

import sys
from pathlib import Path

if __name__ == "__main__" and not __package__:  # run as a script: import this checkout
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from analysis import data  # noqa: E402
from paper_figures import common, style  # noqa: E402
from paper_figures.fig04_environment import draw_plan  # noqa: E402
from psl_repro.outcomes import Outcome  # noqa: E402

FILENAME = "fig08_covert_failures.png"
PER_PANEL = 4
LINESTYLES = ("-", "--", "-.", ":")
OUTCOMES = (Outcome.FAILED, Outcome.WRONG_GOAL)  # the two panels


BY = "place_outcome"


def examples(trials, outcome: str, n: int = PER_PANEL, by: str = BY):
    """Up to n covert runs with this outcome, one per condition first (by trial_id), skipping
    runs that ended at their first step (they have no path to show)."""
    g = trials[(trials["mode"] == "covert") & (trials[by] == outcome) & (trials["n_steps"] > 1)]
    g = g.sort_values("trial_id")
    first = g.drop_duplicates("condition")
    rest = g[~g["trial_id"].isin(first["trial_id"])]
    import pandas as pd

    return first.head(n) if len(first) >= n else pd.concat([first, rest.head(n - len(first))])


def draw(con_or_db_path, out_dir) -> Path:
    with common.connection(con_or_db_path) as con:
        return render(frames(common.Log(con)), out_dir)


def frames(log) -> dict:
    """What Figure 8 shows, read from the log: the trials and the example runs' steps per outcome."""
    tr = log.trials()
    steps = {}
    for outcome in OUTCOMES:
        ex = examples(tr, outcome)
        if len(ex):
            steps[outcome] = data.steps(log.con, ex["trial_id"].tolist())
    return {"plan": log.plan(), "trials": tr, "steps": steps}


#: margins and gaps (figure fractions): room for the two-line title, the panel titles, the labels and the legends of up to PER_PANEL runs below the maps
LAYOUT = {"left": 0.06, "right": 0.99, "bottom": 0.18, "top": 0.87, "wspace": 0.12}


def render(f: dict, out_dir) -> Path:
    """Figure 8 from ``frames``' result alone."""
    plan, tr = f["plan"], f["trials"]
    with style.context():
        fig = style.figure(11.5, 6.4, fixed=LAYOUT)
        axes = fig.subplots(1, 2, sharex=True, sharey=True)
        for ax, outcome in zip(axes, OUTCOMES):
            draw_plan(ax, plan, area_names=False)
            common.map_axes(ax, plan, pad=1.5)
            ex = examples(tr, outcome)
            n_all = int(((tr["mode"] == "covert") & (tr[BY] == outcome)).sum())
            title = "failed (no goal reached)" if outcome == Outcome.FAILED else "wrong goal reached"
            ax.set_title(f"covert, {title}: {len(ex)} of {n_all} runs")
            if not len(ex):
                common.note(ax, f"no covert run in this log has place outcome '{outcome}'")
                continue
            st = f["steps"][outcome]
            for k, (_, r) in enumerate(ex.iterrows()):
                g = st[st["trial_id"] == r["trial_id"]]
                c = style.context_color(r["context"], plan.contexts)
                end = r["end_reason"] if outcome == Outcome.FAILED else f"place reached {r['place_goal']} at {r['place_time_s']:.1f} s"
                path = r["reached_goal"] if isinstance(r["reached_goal"], str) else "none"
                ax.plot(g["x"], g["y"], color=c, ls=LINESTYLES[k % 4], lw=1.4, zorder=7,
                        label=f"{r['trial_id']}: {r['condition']} ({end}; path goal: {path})")
                common.place_track(ax, g, c, zorder=6, ms=1.8, alpha=0.45)
                ax.plot(g["x"].iloc[:1], g["y"].iloc[:1], "o", color=c, ms=4, zorder=8)
                ax.plot(g["x"].iloc[-1:], g["y"].iloc[-1:], "x", color=c, ms=7, mew=1.8, zorder=8)
            ax.legend(loc="upper left", bbox_to_anchor=(0.0, -0.08), frameon=False, fontsize=style.SMALL_SIZE)
        fig.suptitle("Figure 8: covert runs that failed or reached another goal by the imagined place\ncolour: the "
                     "goal's context; line: dead-reckoned path (o start, × end); dots: imagined places")
        return style.save(fig, Path(out_dir) / FILENAME)


if __name__ == "__main__":
    raise SystemExit(common.main(draw, __doc__))
