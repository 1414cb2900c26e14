"""``replay``: an animated GIF of one trial from the log (robot or imagined robot, laser rays,
matching hypotheses), drawn with matplotlib's PillowWriter."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from psl_repro.errors import UsageError

MAX_FRAMES = 60
FPS = 8


def replay(con, trial_id: int, out: Path, max_frames: int = MAX_FRAMES) -> tuple[Path, int]:
    from matplotlib.animation import FuncAnimation, PillowWriter
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.collections import LineCollection
    from matplotlib.patches import Circle

    from analysis import data
    from paper_figures import common, style
    from paper_figures.fig04_environment import draw_plan

    data.check_log(con)
    rows = con.execute("SELECT * FROM trials WHERE trial_id = ?", [int(trial_id)]).df()
    if not len(rows):
        lo_hi = con.execute("SELECT min(trial_id), max(trial_id), count(*) FROM trials").fetchall()[0]
        if not lo_hi[2]:
            raise UsageError(f"--trial {trial_id}: the log holds no trials (a demonstrate or import-demos log?)")
        raise UsageError(f"--trial {trial_id}: no such trial in the log (trial ids {lo_hi[0]}..{lo_hi[1]}, {lo_hi[2]} trials)")
    row = rows.iloc[0]
    plan = data.plan_from_log(con)
    st = data.steps(con, [trial_id])
    las = data.laser(con, trial_id)
    idx = np.unique(np.linspace(0, len(st) - 1, min(max_frames, len(st))).round().astype(int))
    c = style.context_color(row["context"], plan.contexts)
    with style.context():
        fig = style.figure(7.0, 6.4)
        FigureCanvasAgg(fig)
        ax = fig.add_subplot()
        draw_plan(ax, plan, area_names=False)
        common.map_axes(ax, plan, pad=1.0)
        what = "robot (true pose, real scans)" if row["mode"] == "overt" else "imagined robot (dead-reckoned pose, generated scans)"
        ax.set_title(f"trial {trial_id}: {row['condition']}, {row['mode']}: {what}", fontsize=style.FONT_SIZE)
        path, = ax.plot([], [], color=c, lw=1.4, zorder=6)
        rays = LineCollection([], colors=common.RAY_COLOR, linewidths=0.6, zorder=5)
        ax.add_collection(rays)
        body = Circle((st["x"][0], st["y"][0]), 0.3, fc=c, ec="black", alpha=0.8, zorder=7)
        ax.add_patch(body)
        head, = ax.plot([], [], color="black", lw=1.5, zorder=8)
        info = ax.text(0.02, 0.02, "", transform=ax.transAxes, fontsize=style.SMALL_SIZE + 1, va="bottom",
                       bbox=dict(fc="white", ec="#888888", alpha=0.9), zorder=9)

        def frame(k):
            i = idx[k]
            x, y, th = st["x"][i], st["y"][i], st["theta"][i]
            path.set_data(st["x"][: i + 1], st["y"][: i + 1])
            rays.set_segments(common.rays(x, y, th, las[i]))
            body.center = (x, y)
            head.set_data([x, x + 0.45 * np.cos(th)], [y, y + 0.45 * np.sin(th)])
            fb = " (fallback)" if bool(st["fallback"][i]) else ""
            info.set_text(f"t = {st['t'][i]:5.2f} s   matching hypotheses: {int(st['n_matching'][i])}{fb}\n"
                          f"outcome: {row['outcome']} ({row['end_reason']})")
            return path, rays, body, head, info

        anim = FuncAnimation(fig, frame, frames=len(idx), blit=False)
        out = Path(out)
        out.parent.mkdir(parents=True, exist_ok=True)
        anim.save(str(out), writer=PillowWriter(fps=FPS), dpi=80)
    return out, len(idx)
