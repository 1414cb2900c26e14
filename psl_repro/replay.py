"""``replay``: an animated GIF of one trial from the log, drawn with matplotlib's PillowWriter.

It shows what the explorer shows (docs/explore.md): the true (overt) or dead-reckoned (covert)
path, the imagined-place track coloured by time, the robot, and the current scan as 20 sector
rays: the true scan overtly, the imagined scan at the imagined place covertly (Section 7,
Figures 10 and 11). By default every step at real time (20 frames per second, one per 50 ms
step); ``max_frames`` thins it evenly and keeps the real-time length."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from psl_repro.errors import UsageError
from psl_repro.outcomes import STEP_SECONDS

DPI = 80


def frame_steps(n_steps: int, max_frames: int | None = None,
                step_seconds: float = STEP_SECONDS) -> tuple[np.ndarray, float]:
    """The steps drawn and the frame rate that plays them at real time: every step at one frame
    per step (20 fps), or ``max_frames`` evenly spread steps at the rate that keeps the trial's
    duration. ``step_seconds``: the log's control step."""
    if n_steps <= 0:
        return np.zeros(0, dtype=int), 1.0 / step_seconds
    if max_frames is None or max_frames >= n_steps:
        return np.arange(n_steps), 1.0 / step_seconds
    idx = np.unique(np.linspace(0, n_steps - 1, max_frames).round().astype(int))
    return idx, len(idx) / max(step_seconds, n_steps * step_seconds)


def replay(con, trial_id: int, out: Path, max_frames: int | None = None) -> tuple[Path, int]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from PIL import Image
    from matplotlib.collections import LineCollection
    from matplotlib.patches import Circle

    from analysis import data
    from paper_figures import common, style
    from paper_figures.fig04_environment import draw_plan
    from psl_repro.explore.data import imagined_poses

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
    # the demonstration's heading at each step's imagined place (the pose the percept was recorded at)
    heading = con.execute("""SELECT d.theta FROM trial_events e LEFT JOIN demo_events d
                             ON d.demo_id = e.source_demo_id AND d.step = e.source_step
                             WHERE e.trial_id = ? ORDER BY e.step""", [int(trial_id)]).fetchnumpy()["theta"]
    imag = imagined_poses(st["x"], st["y"], st["theta"], st["place_x"], st["place_y"],
                          np.ma.filled(np.ma.masked_invalid(np.ma.asarray(heading, dtype=float)), np.nan))
    covert = row["mode"] == "covert"
    dt = data.step_seconds(con)
    idx, fps = frame_steps(len(st), max_frames, dt)
    c = style.context_color(row["context"], plan.contexts)
    with style.context():
        fig = style.figure(7.0, 6.4)
        canvas = FigureCanvasAgg(fig)
        fig.set_dpi(DPI)
        ax = fig.add_subplot()
        draw_plan(ax, plan, area_names=False)
        common.map_axes(ax, plan, pad=1.0)
        what = "true path and scans" if not covert else "dead-reckoned path, imagined scans at the imagined places"
        ax.set_title(f"trial {trial_id}: {row['condition']}, {row['mode']}: {what}", fontsize=style.FONT_SIZE)
        path, = ax.plot([], [], color=c, lw=1.4, zorder=6, ls="--" if covert else "-")
        n = max(1, len(st) - 1)
        places = ax.scatter([], [], s=4, c=[], cmap="viridis", vmin=0, vmax=n * dt, zorder=4)
        pxy = st[["place_x", "place_y"]].to_numpy(dtype=float)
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
            seen = np.isfinite(pxy[: i + 1, 0])
            places.set_offsets(pxy[: i + 1][seen])
            places.set_array(np.flatnonzero(seen) * dt)
            # the scan: the true one at the robot overtly, the imagined one at the imagined place covertly
            sx, sy, sth = imag[i] if covert else (x, y, th)
            rays.set_segments(common.rays(sx, sy, sth, las[i]) if np.isfinite(sx) else [])
            bx, by, bth = (sx, sy, sth) if covert and np.isfinite(sx) else (x, y, th)
            body.center = (bx, by)
            head.set_data([bx, bx + 0.45 * np.cos(bth)], [by, by + 0.45 * np.sin(bth)])
            fb = " (fallback)" if bool(st["fallback"][i]) else ""
            where = "imagined robot at the imagined place" if covert else "robot"
            info.set_text(f"step {i}  t = {st['t'][i]:5.2f} s   matching hypotheses: {int(st['n_matching'][i])}{fb}\n"
                          f"{where}; dots: imagined places by time\n"
                          f"path: {row['outcome']}, place: {row.get('place_outcome')}, "
                          f"sensory: {row.get('sensory_outcome')} ({row['end_reason']})")
            return path, places, rays, body, head, info

        # the map is drawn once; each frame redraws only the moving artists over it (blitting),
        # so every step of a 1000-step trial stays affordable
        moving = (path, places, rays, body, head, info)
        for a in moving:
            a.set_animated(True)
        canvas.draw()
        background = canvas.copy_from_bbox(fig.bbox)

        def render(k):
            frame(k)
            canvas.restore_region(background)
            for a in moving:
                ax.draw_artist(a)
            return Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3])

        # one palette for the whole GIF, from the last frame (it holds every colour of the track)
        palette = render(len(idx) - 1).quantize(colors=255, method=Image.Quantize.MEDIANCUT)

        def frames():
            for k in range(len(idx)):
                yield render(k).quantize(palette=palette, dither=Image.Dither.NONE)

        from psl_repro.atomic import replacing

        out = Path(out)
        out.parent.mkdir(parents=True, exist_ok=True)
        gen = frames()
        first = next(gen)
        with replacing(out) as tmp:  # a full disk or Ctrl-C leaves the old GIF or none, never half of one
            first.save(tmp, save_all=True, append_images=gen, duration=max(20, round(1000 / fps)), loop=0)
    return out, len(idx)
