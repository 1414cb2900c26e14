"""Figure 7: goal-reach frequencies per condition, overt (true path) and covert (imagined place),
with 95 % bootstrap intervals on "correct", and the overall rates beside the paper's.

    python paper_figures/fig07_goal_rates.py --db DIR/log.duckdb --out DIR/figures
"""

from __future__ import annotations

import sys
from pathlib import Path

if __name__ == "__main__" and not __package__:  # run as a script: import this checkout
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from analysis import metrics, paper  # noqa: E402
from paper_figures import common, style  # noqa: E402
from psl_repro.outcomes import Outcome  # noqa: E402

FILENAME = "fig07_goal_rates.png"
OUTCOME_STYLE = {  # face colour, hatch: greys, so they never clash with the context colours
    Outcome.CORRECT: ("#3b3b3b", ""),
    Outcome.WRONG_GOAL: ("#a6a6a6", ""),
    Outcome.FAILED: ("#ffffff", "////"),
}
OUTCOME_LABEL = {Outcome.CORRECT: "correct goal", Outcome.WRONG_GOAL: Outcome.WRONG_GOAL.label,
                 Outcome.FAILED: f"{Outcome.FAILED} (no goal)"}


def stacked(ax, x, fractions, width):
    bottom = np.zeros(len(x))
    for o in metrics.OUTCOMES:
        fc, hatch = OUTCOME_STYLE[o]
        v = np.nan_to_num(np.asarray([f[o] for f in fractions], float))
        ax.bar(x, 100 * v, width, bottom=100 * bottom, color=fc, hatch=hatch, edgecolor="#333333", lw=0.5)
        bottom += v


def headline_outcomes(trials):
    """The trials with a ``headline`` outcome column: overt the path's, covert the imagined place's."""
    cov = trials["mode"] == "covert"
    col = trials["place_outcome"] if "place_outcome" in trials else trials["outcome"]
    return trials.assign(headline=trials["outcome"].where(~cov, col))


def draw(con_or_db_path, out_dir) -> Path:
    with common.connection(con_or_db_path) as con:
        return render(frames(common.Log(con)), out_dir)


def frames(log) -> dict:
    """What Figure 7 shows: the trials, the floor plan and the goal rates with their intervals."""
    tr = log.trials()
    r = log.judged()
    if r is not None and r["seed"] == metrics.DEFAULT_SEED and r["judged"] and "place_outcome" in tr:
        # the report's rates are the same per-group bootstraps (docs/performance.md, Report)
        rates, overall = (headline_from_judged(d) for d in (r["judged_condition"], r["judged"]))
        path_rates, path_all = r["judged_condition"]["path"], r["judged"]["path"]
    else:
        # the headline judgement: overt by the true path, covert by the imagined place (Section 7's
        # by-eye judgement); the diamonds give the covert dead-reckoned path beside it
        headline = headline_outcomes(tr)
        rates = metrics.goal_rates(headline, ("mode", "condition"), outcome="headline")
        overall = metrics.goal_rates(headline, ("mode",), outcome="headline")
        path_rates = metrics.goal_rates(tr, ("mode", "condition"), outcome="outcome")
        path_all = metrics.goal_rates(tr, ("mode",), outcome="outcome")
    return {"trials": tr, "plan": log.plan(), "rates": rates, "overall": overall, "path_rates": path_rates,
            "path_all": path_all}


def headline_from_judged(judged: dict):
    """goal_rates of headline_outcomes from metrics.judged_rates' frames: each group's rates depend on
    its own runs only, so overt groups are the path's rows and covert groups the imagined place's."""
    import pandas as pd

    path, place = judged["path"], judged["place"]
    return pd.concat([path[path["mode"] != "covert"], place[place["mode"] == "covert"]]).sort_index()


#: margins and gap (figure fractions): room for the title, the two-line condition names and the legend;
#: the panels as wide as constrained layout made them
LAYOUT = {"left": 0.048, "right": 0.996, "bottom": 0.155, "top": 0.9, "wspace": 0.124}


def render(f: dict, out_dir) -> Path:
    """Figure 7 from ``frames``' result alone."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    tr, plan, rates, overall, path_rates, path_all = (f[k] for k in ("trials", "plan", "rates", "overall",
                                                                    "path_rates", "path_all"))
    with style.context():
        fig = style.figure(11.0, 4.6, fixed=LAYOUT)
        gs = fig.add_gridspec(1, 2, width_ratios=[4.2, 1.3])
        ax, ax2 = fig.add_subplot(gs[0]), fig.add_subplot(gs[1])
        conds = list(dict.fromkeys(tr["condition"]))
        w = 0.38
        for k, mode in enumerate(metrics.MODES):
            r = rates[rates["mode"] == mode].set_index("condition").reindex(conds)
            x = np.arange(len(conds)) + (k - 0.5) * w
            stacked(ax, x, [row for _, row in r.iterrows()], w * 0.92)
            # as floats: a log without trials gives empty columns of objects
            lo = 100 * r[f"{Outcome.CORRECT}_lo"].to_numpy(dtype=float)
            hi = 100 * r[f"{Outcome.CORRECT}_hi"].to_numpy(dtype=float)
            c = 100 * r[Outcome.CORRECT].to_numpy(dtype=float)
            ok = np.isfinite(lo)
            ax.errorbar(x[ok], c[ok], yerr=[c[ok] - lo[ok], hi[ok] - c[ok]], fmt="none", ecolor="#d4a017",
                        elinewidth=1.2, capsize=2)
            if mode == "covert":
                sc = path_rates[path_rates["mode"] == mode].set_index("condition").reindex(conds)[Outcome.CORRECT]
                ax.plot(x, 100 * sc.to_numpy(), "D", ms=4.5, mfc="#d4a017", mec="black", mew=0.6, zorder=5)
            for xi, n in zip(x, r["n"].fillna(0).astype(int)):
                ax.text(xi, 101.5, f"{mode[0].upper()}", ha="center", va="bottom", fontsize=style.SMALL_SIZE)
                if n == 0:
                    ax.text(xi, 50, "no runs", rotation=90, ha="center", va="center", fontsize=style.SMALL_SIZE)
        labels = [cnd.replace("-", "→\n") for cnd in conds]
        ax.set_xticks(np.arange(len(conds)), labels)
        for t, cnd in zip(ax.get_xticklabels(), conds):
            goal = cnd.split("-", 1)[1]
            if goal in plan.goal_areas:
                t.set_color(style.context_color(plan.behavior_for_goal(goal).context, plan.contexts))
        ax.set_ylabel("runs [%]")
        ax.set_ylim(0, 108)
        n_rep = tr.groupby(["condition", "mode"]).size()
        lo_n, hi_n = (int(n_rep.min()), int(n_rep.max())) if len(n_rep) else (0, 0)
        ax.set_title(f"per condition (O = overt, C = covert; {lo_n if lo_n == hi_n else f'{lo_n}–{hi_n}'} runs "
                     "each; whiskers: 95 % bootstrap interval of correct)")
        if not len(tr):
            common.note(ax, "the log holds no trials")
        # overall, ours against the paper's
        fr, names = [], []
        for mode in metrics.MODES:
            r = overall[overall["mode"] == mode]
            fr.append(r.iloc[0] if len(r) else {o: np.nan for o in metrics.OUTCOMES})
            names.append(f"{mode}\nours")
            fr.append(paper.GOAL_RATES[mode])
            names.append(f"{mode}\npaper")
        x = np.array([0, 0.9, 2.2, 3.1])
        stacked(ax2, x, fr, 0.8)
        for xi, f in zip(x, fr):
            ax2.text(xi, 100 * np.nan_to_num(f[Outcome.CORRECT]) / 2, f"{100 * np.nan_to_num(f[Outcome.CORRECT]):.0f}",
                     ha="center", va="center", color="white", fontsize=style.SMALL_SIZE + 1, fontweight="bold")
        for xi, mode in ((2.2, "covert"),):
            r = path_all[path_all["mode"] == mode]
            if len(r):
                ax2.plot([xi], [100 * r[Outcome.CORRECT].iloc[0]], "D", ms=5, mfc="#d4a017", mec="black", mew=0.6, zorder=5)
        ax2.set_xticks(x, names)
        ax2.set_ylim(0, 108)
        ax2.set_ylabel("runs [%]")
        ax2.set_title("all conditions")
        handles = [Patch(fc=OUTCOME_STYLE[o][0], hatch=OUTCOME_STYLE[o][1], ec="#333333", label=OUTCOME_LABEL[o])
                   for o in metrics.OUTCOMES]
        handles.append(Line2D([], [], ls="none", marker="D", ms=5, mfc="#d4a017", mec="black",
                              label="covert: correct by the dead-reckoned path"))
        style.bottom_legend(fig, handles=handles, ncol=4)
        style.suptitle(fig, "Figure 7: goal-reach frequencies (overt by the true path, covert by the imagined "
                       "place: the report's headline judgement)")
        return style.save(fig, Path(out_dir) / FILENAME)


if __name__ == "__main__":
    raise SystemExit(common.main(draw, __doc__))
