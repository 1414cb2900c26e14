"""Diagnostic (not a figure of the paper): where overt runs first lose their match.

Each dot is the first step of an overt run at which no hypothesis matched (the fallback
drove), coloured by the goal's context; the grey line joins it to the nearest demonstrated
event's pose (analysis/lost_match.py). Right: which dimensions the nearest event missed.

    python paper_figures/diag_lost_matches.py --db DIR/log.duckdb --out DIR/figures
"""

from __future__ import annotations

import sys
from pathlib import Path

if __name__ == "__main__" and not __package__:  # run as a script: import this checkout
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from paper_figures import common, style  # noqa: E402
from paper_figures.fig04_environment import draw_plan  # noqa: E402
from psl_repro import events as E  # noqa: E402

FILENAME = "diag_lost_matches.png"


def draw(con_or_db_path, out_dir) -> Path:
    with common.connection(con_or_db_path) as con:
        return render(frames(common.Log(con)), out_dir)


def frames(log) -> dict:
    """What the diagnostic shows: the floor plan, the trials and analysis.lost_match.from_log."""
    return {"plan": log.plan(), "trials": log.trials(), "losses": log.losses()}


#: margins and gaps (figure fractions): room for the title, the two-line panel title, the labels and the rotated dimension names
LAYOUT = {"left": 0.052, "right": 0.99, "bottom": 0.1, "top": 0.875, "wspace": 0.12}


def render(f: dict, out_dir) -> Path:
    """The diagnostic from ``frames``' result alone."""
    plan, tr, lo = f["plan"], f["trials"], f["losses"]
    with style.context():
        fig = style.figure(11.5, 5.6, fixed=LAYOUT)
        ax, bx = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.6, 1]})
        draw_plan(ax, plan, area_names=False)
        common.map_axes(ax, plan, pad=1.0)
        n_overt = int((tr["mode"] == "overt").sum())
        ax.set_title(f"first lost match of {len(lo)} of {n_overt} overt runs")
        if not len(lo):
            common.note(ax, "no overt run lost its match")
            common.note(bx, "no overt run lost its match")
        else:
            ctx = tr.set_index("trial_id").loc[lo["trial_id"], "context"].to_numpy()
            for c in dict.fromkeys(ctx):
                m = ctx == c
                g = lo[m]
                ax.plot(np.vstack([g["x"], g["nearest_x"]]), np.vstack([g["y"], g["nearest_y"]]),
                        color="#999999", lw=0.6, zorder=6)
                ax.plot(g["x"], g["y"], "o", ms=3.5, color=style.context_color(c, plan.contexts), zorder=7,
                        label=f"goal context {c} ({int(m.sum())})")
            ax.legend(loc="upper left", frameon=False)
            counts = np.zeros(E.D, int)
            for dims in lo["missed_dims"]:
                for d in filter(None, str(dims).split(",")):
                    counts[E.DIMS.index(d)] += 1
            bx.bar(np.arange(E.D), counts, color="#555555")
            bx.set_xticks(np.arange(E.D), [d.replace("laser_", "s") for d in E.DIMS], rotation=90)
            bx.set_ylabel("first losses where this dimension missed")
            bx.yaxis.get_major_locator().set_params(integer=True)
            share = float(lo["motor_missed"].mean())
            bx.set_title(f"dimensions missed by the nearest demonstrated event\n"
                         f"(a motor dimension in {100 * share:.0f} % of the losses)")
        fig.suptitle("Diagnostic: where overt runs first lose their match (grey: to the nearest demonstrated event)")
        return style.save(fig, Path(out_dir) / FILENAME)


if __name__ == "__main__":
    raise SystemExit(common.main(draw, __doc__))
