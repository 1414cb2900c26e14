"""Diagnostic (not a figure of the paper): the take-over of a demonstrated route.

For the demonstrated condition with the most lost overt runs (bathroom → elevator, GoOut, on
the default apartment; analysis/takeover.py): left, the floor plan with the route's first
demonstration coloured by the share of the draw's power held by hypotheses of other origins
(targets recorded in another behaviour's demonstrations) for a robot driving it exactly, where
each lost run's take-over began (open circle) and where its course turned away from the route
(cross, coloured by the goal it reached), and where the demonstration check's failed runs
turned away (black triangles, PSL trained on the behaviour alone). Middle: matching hypotheses
per origin along the route, and the other origins' power share. Right: per lost run, who
drew the targets in the 2 s before the turn-away.

    python paper_figures/diag_takeover.py --db DIR/log.duckdb --out DIR/figures
"""

from __future__ import annotations

import sys
from pathlib import Path

if __name__ == "__main__" and not __package__:  # run as a script: import this checkout
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from paper_figures import common, style  # noqa: E402
from analysis import takeover  # noqa: E402
from paper_figures.fig04_environment import draw_plan  # noqa: E402

FILENAME = "diag_takeover.png"
FALLBACK_COLOR = "#bbbbbb"


def draw(con_or_db_path, out_dir) -> Path:
    with common.connection(con_or_db_path) as con:
        return render(frames(common.Log(con)), out_dir)


def frames(log) -> dict:
    """The floor plan and analysis.takeover.diagnose of the log."""
    return {"plan": log.plan(), "takeover": log.takeover()}


#: the panels' places (inches from the lower left corner: left, bottom, width, height), as large as
#: constrained layout made them: the plan (its colour bar beside it), who matches (its twin's label
#: on the right), who drove
MAP, MATCHES, DROVE = (0.59, 0.51, 4.01, 4.42), (5.86, 0.51, 3.85, 4.42), (10.75, 0.51, 3.21, 4.42)
#: the trial ids below the last panel are drawn upright: the panels' bottom rises by this much per digit
#: over three (inches)
DIGIT = 0.065


def places(runs) -> list[tuple[float, ...]]:
    """MAP, MATCHES and DROVE, their bottom raised for trial ids of more than three digits."""
    digits = max([len(str(t)) for t in runs["trial_id"]] if len(runs) else [0])
    rise = DIGIT * max(0, digits - 3)
    return [(left, bottom + rise, width, height - rise) for left, bottom, width, height in (MAP, MATCHES, DROVE)]


def render(f: dict, out_dir) -> Path:
    """The diagnostic from ``frames``' result alone."""
    plan, diag = f["plan"], f["takeover"]
    b = takeover.focus(diag)
    runs = diag["runs"] if b is not None else []
    runs = runs[runs["behavior"] == b] if len(runs) else runs
    with style.context():
        fig = style.figure(14.0, 5.4, fixed={})
        ax, bx, cx = (style.place(fig, *at) for at in places(runs))
        draw_plan(ax, plan, area_names=False)
        common.map_axes(ax, plan, pad=0.8)
        if b is None:
            common.note(ax, diag.get("why") or "nothing to diagnose")
            for a in (bx, cx):
                common.empty(a, diag.get("why") or "nothing to diagnose")
            return style.save(fig, Path(out_dir) / FILENAME)
        contexts = diag["contexts"]
        route = diag["routes"].get(b)
        check = diag["check"]
        check = check[check["behavior"] == b] if len(check) else check
        if route is not None and len(route):
            sc = ax.scatter(route["x"], route["y"], c=route["other_power_share"], cmap="plasma", vmin=0, vmax=1,
                            s=5, zorder=5)
            ax.apply_aspect()  # the plan's box at its equal aspect: the colour bar beside it, 3/4 as high
            box = ax.get_position()
            w = fig.get_figwidth()
            cax = fig.add_axes((box.x1 + 0.04 / w, box.y0 + box.height / 8, 0.16 / w, box.height * 3 / 4))
            fig.colorbar(sc, cax=cax, label="power share of other origins on the route")
        if len(runs):
            on = runs[runs["onset_x"].notna()]
            ax.plot(np.vstack([on["onset_x"], on["turn_x"]]), np.vstack([on["onset_y"], on["turn_y"]]),
                    color="#888888", lw=0.5, zorder=6)
            ax.plot(on["onset_x"], on["onset_y"], "o", mfc="none", mec="#333333", ms=4, zorder=7,
                    label=f"take-over began ({len(on)})")
            goal_ctx = {bb.goal: bb.context for bb in plan.behaviors}
            for goal, g in runs.groupby(runs["reached_goal"].fillna("-"), sort=True):
                color = style.context_color(goal_ctx[goal], plan.contexts) if goal in goal_ctx else "#777777"
                ax.plot(g["turn_x"], g["turn_y"], "x", color=color, ms=6, mew=1.5, zorder=8,
                        label=f"turned away, reached {goal if goal != '-' else 'no goal'} ({len(g)})")
        if len(check):
            ax.plot(check["turn_x"], check["turn_y"], "^", color="black", ms=5, zorder=8,
                    label=f"check run turned away ({len(check)})")
        ax.legend(loc="lower right", frameon=False, fontsize=style.SMALL_SIZE)  # the empty south-east of the plan
        ax.set_title(f"{b}: {len(runs)} lost overt runs of its own condition")
        if route is not None and len(route):
            for c in contexts:
                n = route[f"n_{c}"].to_numpy(float)
                bx.plot(route["along_m"], np.where(n > 0, n, np.nan), color=style.context_color(c, plan.contexts),
                        lw=1.0, label=f"origin {c}")
            bx.set_yscale("log")
            bx.set_xlabel(f"metres along the {b} route (its first demonstration)")
            bx.set_ylabel("matching hypotheses, by origin")
            tx = bx.twinx()
            tx.plot(route["along_m"], route["other_power_share"], color="black", lw=0.8, ls=":",
                    label="other origins' power share")
            tx.set_ylim(0, 1)
            tx.set_ylabel("other origins' share of the draw's power")
            if len(runs):
                tx.plot(runs["turn_along_m"], np.full(len(runs), 0.97), "x", color="#333333", ms=4,
                        label="lost runs: turned away")
                tx.plot(runs["onset_along_m"], np.full(len(runs), 0.92), "o", mfc="none", mec="#333333", ms=3,
                        label="lost runs: take-over began")
            if len(check):
                tx.plot(check["turn_along_m"], np.full(len(check), 0.87), "^", color="black", ms=4,
                        label="check runs: turned away")
            h1, l1 = bx.get_legend_handles_labels()
            h2, l2 = tx.get_legend_handles_labels()
            bx.legend(h1 + h2, l1 + l2, loc="lower left", frameon=False, fontsize=style.SMALL_SIZE)
            bx.set_title("who matches along the route (an exact drive, the run's λ)")
        else:
            common.empty(bx, "no model to recompute the matches (model file missing)")
        if len(runs):
            r = runs.sort_values("trial_id").reset_index(drop=True)
            bottom = np.zeros(len(r))
            fb = r["window_fallback"].fillna(0).to_numpy()
            psl = 1.0 - fb
            for c in contexts:
                share = r.get(f"drawn_{c}")
                v = (share.fillna(0).to_numpy() if share is not None else np.zeros(len(r))) * psl
                cx.bar(np.arange(len(r)), v, bottom=bottom, color=style.context_color(c, plan.contexts),
                       label=f"drawn: origin {c}")
                bottom += v
            cx.bar(np.arange(len(r)), fb, bottom=bottom, color=FALLBACK_COLOR, label="fallback drove")
            cx.set_xticks(np.arange(len(r)), [str(t) for t in r["trial_id"]], rotation=90,
                          fontsize=style.SMALL_SIZE)
            cx.set_xlabel("lost run (trial id)")
            cx.set_ylabel("share of the 2 s before the turn-away")
            cx.set_ylim(0, 1.15)
            cx.legend(loc="upper right", frameon=False, fontsize=style.SMALL_SIZE, ncol=2)
            cx.set_title("who drove before the turn-away")
        else:
            common.empty(cx, "no lost run")
        style.suptitle(fig, "Diagnostic: where a demonstrated route is taken over by the other behaviours' "
                       "hypotheses (analysis/takeover.py)")
        return style.save(fig, Path(out_dir) / FILENAME)


if __name__ == "__main__":
    raise SystemExit(common.main(draw, __doc__))
