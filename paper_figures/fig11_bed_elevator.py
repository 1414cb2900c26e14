"""Figure 11: the bed->elevator distortion: paths, the percept localisation of one covert run
with its skip (magnified), and the resemblance to the elevator-approach percepts over time.

    python paper_figures/fig11_bed_elevator.py --db DIR/log.duckdb --out DIR/figures
"""

from __future__ import annotations

import sys
from pathlib import Path

if __name__ == "__main__" and not __package__:  # run as a script: import this checkout
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from analysis import data, distortions  # noqa: E402
from paper_figures import common, style  # noqa: E402
from paper_figures.fig04_environment import draw_plan  # noqa: E402
from paper_figures.fig10_storage_room import MODE_COLOR  # noqa: E402

FILENAME = "fig11_bed_elevator.png"
SRC_COLOR = "#E69F00"


def example(runs):
    """A typical covert run by a stated rule: among the covert runs with a skip, the one whose skip
    time is nearest their median (ties: lowest trial_id); else the first covert run."""
    cov = runs[runs["mode"] == "covert"].sort_values("trial_id")
    sk = cov.dropna(subset=["skip_s"])
    if len(sk):
        return sk.assign(_d=(sk["skip_s"] - sk["skip_s"].median()).abs()).sort_values(["_d", "trial_id"]).iloc[0]
    return cov.iloc[0] if len(cov) else None


def skip_counts(runs) -> str:
    """How often the detector fires, in both modes: a jump found in overt runs too is no lost segment."""
    return ", ".join(f"{m} {int(runs.loc[runs['mode'] == m, 'skip_s'].notna().sum())} of {int((runs['mode'] == m).sum())}"
                     for m in ("covert", "overt"))


def draw(con_or_db_path, out_dir) -> Path:
    with common.connection(con_or_db_path) as con:
        return render(frames(common.Log(con)), out_dir)


def frames(log) -> dict:
    """What Figure 11 shows: analysis.distortions.abbreviation and the floor plan with its rooms."""
    return {"result": log.abbreviation(), "plan": data.rooms_plan(log.plan())[0]}


#: the panels' places (inches from the lower left corner: left, bottom, width, height), as large as
#: constrained layout made them: the paths; the magnified jump (its limits widened to fill the place at
#: an equal aspect: :func:`filling`) with its colour bar to the right; the resemblance below it
PATHS = (0.75, 0.51, 4.95, 6.25)
MAGNIFIED = (6.5, 3.53, 4.69, 3.0)
COLORBAR = (11.32, 3.83, 0.12, 2.4)
RESEMBLANCE = (6.5, 0.51, 4.69, 1.99)


def filling(x0: float, x1: float, y0: float, y1: float, width: float, height: float) -> tuple[float, ...]:
    """The limits ``x0, x1, y0, y1`` widened about their centre along one axis, so that a place of
    ``width`` x ``height`` shows them at an equal aspect: the magnified view fills its place."""
    scale = max((x1 - x0) / width, (y1 - y0) / height)  # metres per inch
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    return cx - scale * width / 2, cx + scale * width / 2, cy - scale * height / 2, cy + scale * height / 2


def render(f: dict, out_dir) -> Path:
    """Figure 11 from ``frames``' result alone."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Rectangle
    res, plan = f["result"], f["plan"]
    with style.context(style.DENSE):
        fig = style.figure(12.0, 7.6, fixed={})
        am, az, ar = (style.place(fig, *at) for at in (PATHS, MAGNIFIED, RESEMBLANCE))
        for ax in (am, az):
            draw_plan(ax, plan, area_names=False)
        common.map_axes(am, plan, pad=1.0)
        xmin, ymin, xmax, ymax = plan.bounds
        am.set_ylim(ymin - 5.0, ymax + 0.5)  # room for the legend below the plan
        style.suptitle(fig, f"Figure 11: {res.get('condition', '').replace('-', ' → ')}: paths, imagined places and "
                       "a jump ahead" + (f"\n(runs with a jump: {skip_counts(res['runs'])})" if res.get("available") else ""))
        if not res.get("available"):
            for ax in (am, az):
                common.note(ax, f"not available: {res.get('note')}")
            common.empty(ar, f"not available: {res.get('note')}")
            return style.save(fig, Path(out_dir) / FILENAME)
        runs, series = res["runs"], res["series"]
        ap = res["approach"]
        for ax in (am, az):
            ax.plot(ap["x"], ap["y"], ".", color=style.context_color(res["behavior"], plan.contexts), ms=1.5,
                    alpha=0.5, zorder=4)
        for _, r in runs.iterrows():
            s = series[int(r["trial_id"])]
            am.plot(s["x"], s["y"], color=MODE_COLOR[r["mode"]], ls=style.MODE_STYLES[r["mode"]], lw=0.6, alpha=0.5, zorder=5)
        ex = example(runs)
        handles = [Line2D([], [], color=MODE_COLOR[m], ls=style.MODE_STYLES[m], label=f"{m} paths ({(runs['mode'] == m).sum()} runs)")
                   for m in ("overt", "covert")]
        handles.append(Line2D([], [], ls="none", marker=".", color=style.context_color(res["behavior"], plan.contexts),
                              label=f"elevator-approach percepts ({res['behavior']} demos, last {distortions.APPROACH_M:g} m)"))
        if ex is not None and "src_x" in series[int(ex["trial_id"])]:
            s = series[int(ex["trial_id"])]
            am.plot(s["x"], s["y"], color=MODE_COLOR["covert"], lw=1.6, zorder=7)
            am.plot(s["src_x"], s["src_y"], color=SRC_COLOR, ls="none", zorder=8, marker=".", ms=2.5)
            # magnified: the imagined places alone, as points coloured by time (a line would draw every jump)
            sc = az.scatter(s["src_x"], s["src_y"], c=s["t"], cmap="viridis", s=7, zorder=8, lw=0)
            fig.colorbar(sc, cax=style.place(fig, *COLORBAR)).set_label("time [s]")
            handles += [Line2D([], [], color=MODE_COLOR["covert"], lw=1.6, label=f"covert trial {ex['trial_id']}: dead-reckoned path"),
                        Line2D([], [], color=SRC_COLOR, marker=".", ls="none",
                               label=f"trial {ex['trial_id']}: imagined places (where its percepts were recorded)")]
            if np.isfinite(ex["skip_s"]):
                fx, fy, tx, ty = ex["skip_from_x"], ex["skip_from_y"], ex["skip_to_x"], ex["skip_to_y"]
                for ax in (am, az):
                    ax.annotate("", xy=(tx, ty), xytext=(fx, fy), zorder=9,
                                arrowprops=dict(arrowstyle="->", color="#9b1c1c", lw=1.6))
                    ax.plot([fx], [fy], "o", mfc="none", mec="#9b1c1c", ms=9, mew=1.5, zorder=9)
                pad = 1.5
                x0, x1, y0, y1 = filling(min(fx, tx) - pad, max(fx, tx) + pad, min(fy, ty) - pad, max(fy, ty) + pad,
                                         *MAGNIFIED[2:])
                az.set_xlim(x0, x1)
                az.set_ylim(y0, y1)
                az.set_title(f"jump ahead at {ex['skip_s']:.1f} s (median-time run)\n"
                             f"from ({fx:.1f}, {fy:.1f}) ({ex['skip_from_room'] or 'no room'}), "
                             f"{ex['skip_m']:.1f} m along the route")
                x0, x1 = az.get_xlim()
                y0, y1 = az.get_ylim()
                am.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ec="#9b1c1c", lw=0.8, ls="--", zorder=9))
                for t in az.texts:
                    t.set_clip_on(True)
            else:
                common.note(az, f"covert trial {ex['trial_id']}: its percepts never skip ahead by more than "
                                f"{distortions.SKIP_M:g} m")
            az.set_aspect("equal", adjustable="datalim")
            az.set_xlabel("x [m]")
            az.set_ylabel("y [m]")
        else:
            common.note(az, "no covert run to magnify")
        am.legend(handles=handles, loc="lower left", frameon=True, framealpha=0.9, fontsize=style.SMALL_SIZE * style.DENSE)
        am.set_title("paths (all runs)")
        # resemblance over time
        for _, r in runs.iterrows():
            s = series[int(r["trial_id"])]
            lw = 1.4 if ex is not None and r["trial_id"] == ex["trial_id"] else 0.5
            ar.plot(s["t"], s["resemblance"], color=MODE_COLOR[r["mode"]], ls=style.MODE_STYLES[r["mode"]], lw=lw, alpha=0.7)
        ar.axhline(distortions.THRESHOLD, color="#9b1c1c", lw=0.8, ls=":")
        ar.set_ylim(-0.02, 1.05)
        ar.set_xlabel("time [s]")
        ar.set_ylabel("membership [0–1]")
        ar.set_title(f"resemblance to the elevator-approach percepts\n(ε = {distortions.WIDTH} m; dotted: {distortions.THRESHOLD})")
        return style.save(fig, Path(out_dir) / FILENAME)


if __name__ == "__main__":
    raise SystemExit(common.main(draw, __doc__))
