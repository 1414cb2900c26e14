"""Figure 9: overt against covert times per condition: the time to goal of the correct runs (the
correct goal first reached, overt by the true path, covert by the imagined place: one definition
for both modes, analysis/claims.py), with the two-tailed t-tests; the durations of all runs,
which our end rules set, as a second, grey line.

    python paper_figures/fig09_execution_times.py --db DIR/log.duckdb --out DIR/figures
"""

from __future__ import annotations

import sys
from pathlib import Path

if __name__ == "__main__" and not __package__:  # run as a script: import this checkout
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from analysis import metrics, paper  # noqa: E402
from analysis.results import p_text  # noqa: E402
from paper_figures import common, style  # noqa: E402

FILENAME = "fig09_execution_times.png"
MODE_FACE = {"overt": "#4d4d4d", "covert": "#ffffff"}


def durations(g, step_seconds: float):
    """Every run's duration, s (``step_seconds``: the log's step): set by our end rules (a covert
    simulation runs on to rest or the limit)."""
    return g["n_steps"].astype(float) * step_seconds


def time_to_goal(g, mode: str) -> np.ndarray:
    """The time to goal of ``g``'s correct runs of ``mode`` (analysis.claims' definition)."""
    from analysis.claims import _goal_times

    return _goal_times(g, mode)


def draw(con_or_db_path, out_dir) -> Path:
    with common.connection(con_or_db_path) as con:
        return render(frames(common.Log(con)), out_dir)


def frames(log) -> dict:
    """What Figure 9 shows: the trials, the floor plan and the t-tests over all runs."""
    tr, step = log.trials(), log.step_seconds()
    tg = {m: time_to_goal(tr, m) if len(tr) else np.zeros(0) for m in metrics.MODES}
    per = {(c, m): time_to_goal(tr[tr["condition"] == c], m) for c in dict.fromkeys(tr["condition"]) for m in metrics.MODES}
    return {"trials": tr, "plan": log.plan(), "tt": metrics.ttests(tg["overt"], tg["covert"]), "per": per,
            "tt_durations": metrics.duration_tests(tr, step) if len(tr) else metrics.ttests([], []),
            "step_seconds": step}


#: margins (figure fractions): room for the title, the counts above the axes, the labels and the legend
LAYOUT = {"left": 0.045, "right": 0.995, "bottom": 0.165, "top": 0.83}


def render(f: dict, out_dir) -> Path:
    """Figure 9 from ``frames``' result alone."""
    from matplotlib.lines import Line2D
    tr, plan, tt, per, td = f["trials"], f["plan"], f["tt"], f["per"], f["tt_durations"]
    with style.context():
        fig = style.figure(11.0, 4.8, fixed=LAYOUT)
        ax = fig.add_subplot()
        conds = list(dict.fromkeys(tr["condition"]))
        rng = np.random.default_rng(0)  # horizontal jitter of the dots only
        w = 0.36
        for i, cnd in enumerate(conds):
            goal = cnd.split("-", 1)[1]
            col = style.context_color(plan.behavior_for_goal(goal).context, plan.contexts) if goal in plan.goal_areas else "black"
            for k, mode in enumerate(metrics.MODES):
                g = tr[(tr["condition"] == cnd) & (tr["mode"] == mode)]
                x = i + (k - 0.5) * w
                t = per.get((cnd, mode), np.zeros(0))
                if len(t) >= 2:
                    bp = ax.boxplot([t], positions=[x], widths=w * 0.8, patch_artist=True,
                                    showfliers=False, medianprops=dict(color=col, lw=1.6))
                    bp["boxes"][0].set(facecolor=MODE_FACE[mode], alpha=0.35, edgecolor="#333333")
                ax.plot(x + rng.uniform(-w * 0.25, w * 0.25, len(t)), t, "o", ms=3.2,
                        mfc=col if mode == "overt" else "white", mec=col, mew=0.9, alpha=0.9, zorder=4)
                d = durations(g, f["step_seconds"]).to_numpy()
                ax.plot(np.full(len(d), x + w * 0.42), d, "_", ms=4, color="#999999", alpha=0.8, zorder=3)
                ax.text(x, 1.0, f"{mode[0].upper()}\n{len(t)}/{len(g)}", ha="center", va="bottom",
                        fontsize=style.SMALL_SIZE - 0.5, transform=ax.get_xaxis_transform(), clip_on=False)
        ax.set_xticks(np.arange(len(conds)), [c.replace("-", "→\n") for c in conds])
        for t, cnd in zip(ax.get_xticklabels(), conds):
            goal = cnd.split("-", 1)[1]
            if goal in plan.goal_areas:
                t.set_color(style.context_color(plan.behavior_for_goal(goal).context, plan.contexts))
        ax.set_xlim(-0.6, len(conds) - 0.4)
        ax.set_ylim(0, max(55.0, float(np.nan_to_num(durations(tr, f["step_seconds"]).max() if len(tr) else 0)) + 2))  # the ticks too
        ax.set_ylabel("time to goal [s] (correct runs); grey ticks: durations")
        if not len(tr):
            common.note(ax, "the log holds no trials")
        handles = [Line2D([], [], ls="none", marker="o", mfc="#555555", mec="#555555", label="overt time to goal (filled)"),
                   Line2D([], [], ls="none", marker="o", mfc="white", mec="#555555",
                          label="covert time to goal (open; imagined place)"),
                   Line2D([], [], ls="none", marker="_", color="#999999",
                          label="duration of every run (second line: set by our end rules)")]
        style.bottom_legend(fig, handles=handles, ncol=3)
        way = "" if np.isnan(tt["mean_a"]) or np.isnan(tt["mean_b"]) else (
            ", covert longer" if tt["mean_b"] > tt["mean_a"] else ", covert shorter")
        ax.set_title(f"time to goal: overt {tt['mean_a']:.1f} ± {tt['sd_a']:.1f} s (n = {tt['n_a']}), covert "
                     f"{tt['mean_b']:.1f} ± {tt['sd_b']:.1f} s (n = {tt['n_b']}){way}; Welch p = {p_text(tt['welch_p'])} "
                     f"(paper: p < {paper.TIME_TEST_P_BELOW}); durations: Welch p = {p_text(td['welch_p'])}", fontsize=style.FONT_SIZE, pad=26)
        fig.suptitle("Figure 9: time to goal per condition (correct runs); O/C: overt/covert, correct/all runs")
        return style.save(fig, Path(out_dir) / FILENAME)


if __name__ == "__main__":
    raise SystemExit(common.main(draw, __doc__))
