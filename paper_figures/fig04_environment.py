"""Figure 4: the apartment, its numbered areas and the demonstrated paths.

Reads only the log: the floor plan is rebuilt from ``maps.source`` and the paths come from
``demo_events``. Run on its own::

    python paper_figures/fig04_environment.py --db DIR/log.duckdb --out DIR/figures
"""

from __future__ import annotations

import sys
from pathlib import Path

if __name__ == "__main__" and not __package__:  # run as a script: import this checkout
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from paper_figures import style  # noqa: E402
from psl_repro.errors import UsageError  # noqa: E402
from psl_repro.world.floorplan import FloorPlan, load_map_from_source  # noqa: E402

FILENAME = "fig04_environment.png"


def plan_from_log(con) -> FloorPlan:
    """The floor plan the log's demonstrations were recorded on (rebuilt from its TOML source)."""
    row = con.execute("SELECT map_id FROM demos WHERE map_id IS NOT NULL GROUP BY map_id "
                      "ORDER BY count(*) DESC, map_id LIMIT 1").fetchall()
    row = row[0] if row else None
    if row is None:
        rows = con.execute("SELECT map_id FROM maps ORDER BY map_id").fetchall()
        if len(rows) != 1:
            raise UsageError("the log holds no floor plan for its demonstrations (maps table: "
                             f"{len(rows)} rows)")
        row = rows[0]
    found = con.execute("SELECT name, source FROM maps WHERE map_id = ?", [row[0]]).fetchall()
    found = found[0] if found else None
    if found is None:
        raise UsageError(f"the log's demonstrations refer to map {row[0]!r}, which is not in its maps table")
    return load_map_from_source(found[1], f"log map {found[0]!r} ({row[0]})")


def _furniture_label(ax, f) -> None:
    (x0, y0), (x1, y1) = f.polygon.min(axis=0), f.polygon.max(axis=0)
    w, h = x1 - x0, y1 - y0
    long_, short = max(w, h), min(w, h)
    if short < 0.3 or len(f.name) * 0.13 > long_ * 0.95:
        return
    cx, cy = f.polygon.mean(axis=0)
    ax.text(cx, cy, f.name, ha="center", va="center", fontsize=style.SMALL_SIZE - 1.5,
            color=style.FURNITURE_EDGE, rotation=90 if h > 1.4 * w else 0, zorder=2)


def _label_spot(plan: FloorPlan, area, avoid: np.ndarray) -> tuple[float, float]:
    """A spot just outside the area's circle, away from walls, furniture and the paths."""
    d = np.array([[np.cos(ang), np.sin(ang)] for ang in np.deg2rad(np.arange(135, 135 + 360, 45))])
    p = np.array([area.x, area.y]) + (area.radius + 0.3) * d
    pts = np.stack([p, p + np.array([0.0, -0.45])], axis=1)  # per angle: the badge, then the name below it
    # every candidate at once; each point's tests are its own, so the costs are those of one angle at a time
    flat = pts.reshape(-1, 2)
    tight = (plan.clearance(flat) < 0.3).reshape(len(p), 2)
    inside = plan.inside_furniture(flat).reshape(len(p), 2)
    best, best_cost = None, np.inf
    for k in range(len(p)):
        cost = 10.0 * np.sum(tight[k]) + 10.0 * np.sum(inside[k])
        if len(avoid):
            cost += np.sum(np.hypot(*(avoid[:, None, :] - pts[k][None]).transpose(2, 0, 1)) < 0.45) / 20.0
        if cost < best_cost - 1e-9:
            best, best_cost = p[k], cost
    return float(best[0]), float(best[1])


def draw_plan(ax, plan: FloorPlan, area_names: bool = True, avoid: np.ndarray | None = None) -> None:
    """Walls, furniture and numbered area circles on ``ax`` (shared with later figures).

    Area labels are placed away from the points in ``avoid`` (for example the paths drawn).
    """
    from matplotlib.patches import Circle, Polygon
    avoid = np.zeros((0, 2)) if avoid is None else np.asarray(avoid, dtype=float).reshape(-1, 2)
    for f in plan.furniture:
        ax.add_patch(Polygon(f.polygon, closed=True, fc=style.FURNITURE_FACE, ec=style.FURNITURE_EDGE,
                             lw=0.6, zorder=1))
        _furniture_label(ax, f)
    for line in plan.walls:
        ax.plot(line[:, 0], line[:, 1], color=style.WALL_COLOR, lw=2.0, solid_capstyle="projecting", zorder=3)
    for a in plan.areas.values():
        ax.add_patch(Circle((a.x, a.y), a.radius, fill=False, ec=style.AREA_COLOR, lw=0.8, ls=(0, (3, 2)),
                            zorder=4))
        bx, by = _label_spot(plan, a, avoid)
        ax.text(bx, by, str(a.label), ha="center", va="center", fontsize=style.FONT_SIZE, fontweight="bold",
                bbox=dict(boxstyle="circle,pad=0.2", fc="white", ec="black", lw=0.8), zorder=6)
        if area_names:
            ax.text(bx, by - 0.3, a.name, ha="center", va="top", fontsize=style.SMALL_SIZE,
                    color="black", zorder=6,
                    bbox=dict(boxstyle="round,pad=0.1", fc="white", ec="none", alpha=0.7))


def draw(con_or_db_path, out_dir: str | Path) -> Path:
    """Draw Figure 4 from a log (an open connection or the path of ``log.duckdb``)."""
    if isinstance(con_or_db_path, (str, Path)):
        from psl_repro.eventlog import open_log

        con = open_log(con_or_db_path, read_only=True)
        try:
            return draw(con, out_dir)
        finally:
            con.close()
    from paper_figures.common import Log

    return render(frames(Log(con_or_db_path)), out_dir)


def frames(log) -> dict:
    """What Figure 4 shows, read from the log (``log``: paper_figures.common.Log)."""
    from psl_repro.demos.record import load_demos  # here: the process that draws needs only the frames
    return {"plan": log.plan(), "demos": [d for d in load_demos(log.con) if np.isfinite(d.x).any()]}


#: margins (inches): the y tick labels and label, the title, the x tick labels and label
LEFT, RIGHT, TOP, XLABEL = 0.59, 0.05, 0.46, 0.55
#: the legend below the plan (inches): one row per behaviour, its padding and a gap to the edge; AXES_GAP: its
#: distance below the plan as a share of the plan's height (the legend's bbox_to_anchor)
LEGEND_ROW, LEGEND_PAD, AXES_GAP = 0.167, 0.17, 0.07


def layout(width: float, height: float, rows: int) -> dict:
    """Fixed margins (figure fractions) for Figure 4 at ``width`` x ``height`` inches with a legend of
    ``rows`` behaviours below the plan, which is placed ``AXES_GAP`` of its height below it."""
    legend = rows * LEGEND_ROW + LEGEND_PAD
    # bottom = AXES_GAP * (height - TOP - bottom) + legend: the plan's height depends on the margin
    bottom = max(XLABEL, (AXES_GAP * (height - TOP) + legend) / (1.0 + AXES_GAP))
    return {"left": LEFT / width, "right": 1.0 - RIGHT / width, "bottom": bottom / height,
            "top": 1.0 - TOP / height}


def render(f: dict, out_dir: str | Path) -> Path:
    """Figure 4 from ``frames``' result alone."""
    from matplotlib.lines import Line2D
    plan, demos = f["plan"], f["demos"]
    with style.context():
        xmin, ymin, xmax, ymax = plan.bounds
        width = 7.0
        height = min(10.0, width * (ymax - ymin + 1.0) / (xmax - xmin + 1.0) + 0.9)
        fig = style.figure(width, height, fixed=layout(width, height, len(plan.behaviors)))
        ax = fig.add_subplot()
        paths = np.vstack([d.path[np.isfinite(d.path).all(axis=1)] for d in demos]) if demos else None
        draw_plan(ax, plan, avoid=paths[::5] if paths is not None else None)
        known = plan.contexts
        for d in demos:
            c = style.context_color(d.context, known)
            ax.plot(d.x, d.y, color=c, lw=1.1, alpha=0.85, zorder=5, solid_capstyle="round")
            ax.plot(d.x[:1], d.y[:1], "o", ms=2.5, color=c, zorder=5)
        handles = []
        for b in plan.behaviors:
            s, g = plan.areas[b.start], plan.areas[b.goal]
            n = sum(d.behavior == b.name for d in demos)
            handles.append(Line2D([], [], color=style.context_color(b.context, known), lw=1.6,
                                  label=f"{b.name}: {s.name} ({s.label}) → {g.name} ({g.label}), {n} demos"))
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(0.0, -AXES_GAP), ncol=1, frameon=False)
        ax.set_xlim(xmin - 0.5, xmax + 0.5)
        ax.set_ylim(ymin - 0.5, ymax + 0.5)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title(f"Floor plan '{plan.name}' and the {len(demos)} demonstrated paths")
        return style.save(fig, Path(out_dir) / FILENAME)


def main(argv: list[str] | None = None) -> int:
    from paper_figures import common

    return common.main(draw, __doc__, argv)


if __name__ == "__main__":
    raise SystemExit(main())
