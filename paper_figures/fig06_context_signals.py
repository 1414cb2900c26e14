"""Figure 6: per-context prediction error δ and confidence γ over time in a bed->kitchen run,
overt and covert (the runs of Figure 5).

    python paper_figures/fig06_context_signals.py --db DIR/log.duckdb --out DIR/figures
"""

from __future__ import annotations

import sys
from pathlib import Path

if __name__ == "__main__" and not __package__:  # run as a script: import this checkout
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


from analysis import data  # noqa: E402
from paper_figures import common, style  # noqa: E402
from paper_figures.fig05_laser_scans import CONDITION, choose  # noqa: E402

FILENAME = "fig06_context_signals.png"
SMOOTH_S = 1.0


def draw(con_or_db_path, out_dir) -> Path:
    with common.connection(con_or_db_path) as con:
        return render(frames(common.Log(con)), out_dir)


def frames(log) -> dict:
    """What Figure 6 shows, read from the log: per mode the example run of Figure 5 and its signals."""
    tr = log.trials()
    panels = []
    for mode in ("overt", "covert"):
        row, how = choose(tr, mode)
        panels.append((mode, row, how, None if row is None else data.signals(log.con, [row["trial_id"]])))
    return {"plan": log.plan(), "trials": tr, "panels": panels, "step_seconds": log.step_seconds()}


#: margins and gaps (figure fractions): room for the title, the panel titles, the labels and the legend
LAYOUT = {"left": 0.06, "right": 0.99, "bottom": 0.13, "top": 0.9, "wspace": 0.17, "hspace": 0.08}


def render(f: dict, out_dir) -> Path:
    """Figure 6 from ``frames``' result alone."""
    from matplotlib.lines import Line2D
    plan, tr, step = f["plan"], f["trials"], f["step_seconds"]
    with style.context():
        fig = style.figure(10.0, 5.8, fixed=LAYOUT)
        axes = fig.subplots(2, 2, sharex="col")
        contexts = []
        for j, (mode, row, how, sig) in enumerate(f["panels"]):
            ad, ag = axes[0, j], axes[1, j]
            if row is None:
                for ax in (ad, ag):
                    common.note(ax, f"no {mode} {CONDITION} run in this log")
                ad.set_title(f"{mode}: no run")
            else:
                sig["t"] = sig["step"] * step
                contexts = sorted(sig["context"].unique(), key=lambda c: (c not in style.CONTEXT_COLORS, c))
                for c in contexts:
                    g = sig[sig["context"] == c]
                    col = style.context_color(c, plan.contexts)
                    w = 3.0 if c == row["context"] else 1.4
                    ad.plot(g["t"], g["delta"], color=col, lw=0.4, alpha=0.35)
                    ad.plot(g["t"], g["delta"].rolling(int(SMOOTH_S / step), min_periods=1).mean(), color=col, lw=w * 0.6)
                    ag.plot(g["t"], g["gamma"], color=col, lw=w * 0.6)
                extra = "" if not how.startswith(("none", "no path")) else f" ({how.replace('none ', 'no ')})"
                ad.set_title(f"{mode}, trial {row['trial_id']}: {row['outcome'].replace('_', ' ')}{extra}")
                if row["goal_time_s"] == row["goal_time_s"]:
                    for ax in (ad, ag):
                        ax.axvline(row["goal_time_s"], color="black", lw=0.8, ls=":")
            ad.set_ylim(-0.02, 1.05)
            ag.set_ylim(-0.02, 1.05)
            ad.set_ylabel("prediction error δ [0–1]")
            ag.set_ylabel("confidence γ [0–1]")
            ag.set_xlabel("time [s]")
        handles = [Line2D([], [], color=style.context_color(c, plan.contexts), lw=2,
                          label=c + (" (goal context, λ = 1)" if tr.empty or c == tr[tr.condition == CONDITION]["context"].iloc[0] else " (λ = 0.1)"))
                   for c in contexts] if contexts else []
        handles.append(Line2D([], [], color="black", lw=0.8, ls=":", label="goal reached"))
        style.bottom_legend(fig, handles=handles, ncol=len(handles))
        fig.suptitle(f"Figure 6: {CONDITION.replace('-', ' → ')}, δ per context (thin: per step; thick: "
                     f"{SMOOTH_S:g} s mean) and γ per context")
        return style.save(fig, Path(out_dir) / FILENAME)


if __name__ == "__main__":
    raise SystemExit(common.main(draw, __doc__))
