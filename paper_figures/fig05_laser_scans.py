"""Figure 5: laser scans along a bed->kitchen path; overt (real scans) and covert (PSL's
generated scans, drawn at the reconstructed poses), side by side, each with its
imagined-place track (where the demonstrations recorded each predicted percept).

    python paper_figures/fig05_laser_scans.py --db DIR/log.duckdb --out DIR/figures
"""

from __future__ import annotations

import sys
from pathlib import Path

if __name__ == "__main__" and not __package__:  # run as a script: import this checkout
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from analysis import data  # noqa: E402
from paper_figures import common, style  # noqa: E402
from paper_figures.fig04_environment import draw_plan  # noqa: E402
from psl_repro.outcomes import Outcome  # noqa: E402

FILENAME = "fig05_laser_scans.png"
CONDITION = "bed-kitchen"
EVERY_S = 1.0  # one scan drawn per second of the run


def choose(trials, mode: str):
    """The typical run by the rule of common.typical (median-time correct run by the headline
    judgement), and a line saying how typical it is; for covert runs, how many of the runs' dead-
    reckoned paths reach the goal as well."""
    row, how, k, n = common.typical(trials, CONDITION, mode)
    if row is not None and mode == "covert":
        g = trials[(trials["condition"] == CONDITION) & (trials["mode"] == mode)]
        how += (f"; its dead-reckoned path {'reaches' if row['outcome'] == Outcome.CORRECT else 'does not reach'} the "
                f"goal, as in {int((g['outcome'] == Outcome.CORRECT).sum())} of {len(g)} runs")
    return row, how


def panel(ax, plan, row, how: str, mode: str, st, las, step_seconds: float) -> None:
    from matplotlib.collections import LineCollection
    draw_plan(ax, plan, area_names=False)
    common.map_axes(ax, plan)
    if row is None:
        common.note(ax, f"no {mode} {CONDITION} run in this log")
        ax.set_title(f"{mode}: no run")
        return
    k = max(1, int(round(EVERY_S / step_seconds)))
    idx = np.arange(0, len(st), k)
    segs = np.concatenate([common.rays(st["x"][i], st["y"][i], st["theta"][i], las[i]) for i in idx]) if len(idx) else []
    ax.add_collection(LineCollection(segs, colors=common.RAY_COLOR, linewidths=0.35, alpha=0.55, zorder=4))
    c = style.context_color(row["context"], plan.contexts)
    ax.plot(st["x"], st["y"], color=c, lw=1.6, zorder=6)
    ax.plot(st["x"][idx], st["y"][idx], "o", ms=2.2, color=c, zorder=7)
    common.place_track(ax, st, "#000000", zorder=8, label="imagined place (each step)")
    ax.plot([], [], color=c, lw=1.6, label="true path" if mode == "overt" else "dead-reckoned path")
    ax.legend(loc="upper right", fontsize=style.SMALL_SIZE, framealpha=0.9)
    oc = common.HEADLINE[mode][0] if common.HEADLINE[mode][0] in row else "outcome"
    outcome = row[oc] if row[oc] != Outcome.WRONG_GOAL else "another goal"
    judged = "true path" if mode == "overt" else "imagined place"
    ax.set_title(f"{mode} trial {row['trial_id']}: {outcome} by the {judged}", fontsize=style.FONT_SIZE)
    ax.text(0.02, 0.02, f"example: {how}", transform=ax.transAxes, fontsize=style.SMALL_SIZE, color="#333333",
            va="bottom", wrap=True, bbox=dict(fc="white", ec="none", alpha=0.8))


def draw(con_or_db_path, out_dir) -> Path:
    with common.connection(con_or_db_path) as con:
        return render(frames(common.Log(con)), out_dir)


def frames(log) -> dict:
    """What Figure 5 shows, read from the log: per mode the example run, its steps and scans."""
    tr = log.trials()
    panels = []
    for mode in ("overt", "covert"):
        row, how = choose(tr, mode)
        st, las = (None, None) if row is None else (data.steps(log.con, [row["trial_id"]]),
                                                     data.laser(log.con, row["trial_id"]))
        panels.append((mode, row, how, st, las))
    return {"plan": log.plan(), "panels": panels, "step_seconds": log.step_seconds()}


#: margins and gaps (figure fractions): room for the two-line title, the panel titles and the labels
LAYOUT = {"left": 0.052, "right": 0.995, "bottom": 0.075, "top": 0.88, "wspace": 0.06}


def render(f: dict, out_dir) -> Path:
    """Figure 5 from ``frames``' result alone."""
    plan = f["plan"]
    with style.context():
        fig = style.figure(11.5, 6.2, fixed=LAYOUT)
        axes = fig.subplots(1, 2, sharex=True, sharey=True)
        for ax, (mode, row, how, st, las) in zip(axes, f["panels"]):
            panel(ax, plan, row, how, mode, st, las, f["step_seconds"])
        fig.suptitle(f"Figure 5: {CONDITION.replace('-', ' → ')}, one scan (20 sectors) per {EVERY_S:g} s "
                     "drawn from the pose\n(overt: true poses, real scans; covert: reconstructed poses, generated scans)")
        return style.save(fig, Path(out_dir) / FILENAME)


if __name__ == "__main__":
    raise SystemExit(common.main(draw, __doc__))
