"""Figure 9: overt against covert execution times per condition (the durations of all runs,
the paper's sample, Section 7.1), with the two-tailed t-tests over all runs.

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
MARK = {"correct": "o", "wrong_goal": "^", "failed": "x"}
#: The judgement of each mode's markers: overt by the true path, covert by the headline judgement
#: (the imagined place, closest to the paper's by-eye method, Section 7).
OUTCOME_OF = {"overt": "outcome", "covert": "place_outcome"}


def durations(g):
    """The paper's sample for times (Section 7.1, "over all runs"): every run's duration, s."""
    return g["n_steps"].astype(float) * 0.05


def draw(con_or_db_path, out_dir) -> Path:
    with common.connection(con_or_db_path) as con:
        return render(frames(common.Log(con)), out_dir)


def frames(log) -> dict:
    """What Figure 9 shows: the trials, the floor plan and the t-tests over all runs."""
    tr = log.trials()
    return {"trials": tr, "plan": log.plan(), "tt": metrics.duration_tests(tr) if len(tr) else metrics.ttests([], [])}


def render(f: dict, out_dir) -> Path:
    """Figure 9 from ``frames``' result alone."""
    from matplotlib.lines import Line2D
    tr, plan, tt = f["trials"], f["plan"], f["tt"]
    with style.context():
        fig = style.figure(11.0, 4.8)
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
                d = durations(g)
                if len(g) >= 2:
                    bp = ax.boxplot([d], positions=[x], widths=w * 0.8, patch_artist=True,
                                    showfliers=False, medianprops=dict(color=col, lw=1.6))
                    bp["boxes"][0].set(facecolor=MODE_FACE[mode], alpha=0.35, edgecolor="#333333")
                oc = OUTCOME_OF[mode] if OUTCOME_OF[mode] in g else "outcome"
                for o, mk in MARK.items():
                    h = d[(g[oc] == o).to_numpy()]
                    ax.plot(x + rng.uniform(-w * 0.25, w * 0.25, len(h)), h, mk, ms=3.2,
                            mfc=col if mode == "overt" and mk != "x" else "white", mec=col, mew=0.9, alpha=0.9,
                            zorder=4)
                ax.text(x, 1.0, f"{mode[0].upper()}\n{len(g)}", ha="center", va="bottom",
                        fontsize=style.SMALL_SIZE - 0.5, transform=ax.get_xaxis_transform(), clip_on=False)
        ax.set_xticks(np.arange(len(conds)), [c.replace("-", "→\n") for c in conds])
        for t, cnd in zip(ax.get_xticklabels(), conds):
            goal = cnd.split("-", 1)[1]
            if goal in plan.goal_areas:
                t.set_color(style.context_color(plan.behavior_for_goal(goal).context, plan.contexts))
        ax.set_xlim(-0.6, len(conds) - 0.4)
        ax.set_ylim(0, max(55.0, float(np.nan_to_num(durations(tr).max() if len(tr) else 0)) + 2))
        ax.set_ylabel("execution time [s] (duration of the run)")
        if not len(tr):
            common.note(ax, "the log holds no trials")
        handles = [Line2D([], [], ls="none", marker="o", mfc="#555555", mec="#555555", label="overt (filled)"),
                   Line2D([], [], ls="none", marker="o", mfc="white", mec="#555555", label="covert (open)"),
                   Line2D([], [], ls="none", marker="o", mfc="#aaaaaa", mec="#555555", label="correct goal (overt: path, covert: place)"),
                   Line2D([], [], ls="none", marker="^", mfc="#aaaaaa", mec="#555555", label="other goal"),
                   Line2D([], [], ls="none", marker="x", mec="#555555", label="failed")]
        fig.legend(handles=handles, loc="outside lower center", ncol=5, frameon=False)
        way = "" if np.isnan(tt["mean_a"]) or np.isnan(tt["mean_b"]) else (
            ", covert longer" if tt["mean_b"] > tt["mean_a"] else ", covert shorter")
        ax.set_title(f"overt {tt['mean_a']:.1f} ± {tt['sd_a']:.1f} s (n = {tt['n_a']}) against covert "
                     f"{tt['mean_b']:.1f} ± {tt['sd_b']:.1f} s (n = {tt['n_b']}){way}, all runs, two-tailed: Student p = "
                     f"{p_text(tt['student_p'])}, Welch p = {p_text(tt['welch_p'])} (paper: p < "
                     f"{paper.TIME_TEST_P_BELOW})", fontsize=style.FONT_SIZE, pad=26)
        fig.suptitle("Figure 9: durations of all runs per condition (the paper's sample); O/C: overt/covert, runs")
        return style.save(fig, Path(out_dir) / FILENAME)


if __name__ == "__main__":
    raise SystemExit(common.main(draw, __doc__))
