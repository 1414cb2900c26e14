"""Diagnostic (not a figure of the paper): how a covert reenactment holds together, per start
(analysis/coherence.py, docs/coherence.md). Left: the share of the first 10 imagined places in the
start room, overt against covert, beside the share of the demonstration events matching e_1 that
were recorded there (aliasing). Middle: the imagined place's jumps over 2 m per run. Right: the
start-room exit by the path and by the imagined place, overt against covert (the storage start's
is the storage exit of Figure 10).

    python paper_figures/diag_coherence.py --db DIR/log.duckdb --out DIR/figures
"""

from __future__ import annotations

import sys
from pathlib import Path

if __name__ == "__main__" and not __package__:  # run as a script: import this checkout
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from paper_figures import common, style  # noqa: E402
from analysis import coherence, paper  # noqa: E402

FILENAME = "diag_coherence.png"


def draw(con_or_db_path, out_dir) -> Path:
    with common.connection(con_or_db_path) as con:
        return render(frames(common.Log(con)), out_dir)


def frames(log) -> dict:
    """What render draws: the log's coherence instruments (common.Log.coherence)."""
    return {"coherence": log.coherence()}


#: margins and gaps (figure fractions): room for the title, the panel titles and the labels
LAYOUT = {"left": 0.052, "right": 0.995, "bottom": 0.075, "top": 0.86, "wspace": 0.2}


def render(f: dict, out_dir) -> Path:
    c = f["coherence"]
    fig = style.figure(13.0, 4.0, fixed=LAYOUT)
    ax, bx, cx = fig.subplots(1, 3)
    runs = c.runs
    if c.note or not len(runs):
        common.note(ax, c.note or "no runs")
        return style.save(fig, Path(out_dir) / FILENAME)
    starts = sorted(runs["start_area"].unique())
    xs = np.arange(len(starts))
    w = 0.27
    colors = {"overt": "#4c72b0", "covert": "#dd8452", "alias": "#999999"}
    for k, mode in enumerate(("overt", "covert")):
        m = [runs.loc[(runs["start_area"] == s) & (runs["mode"] == mode), "start_room_share"].mean() for s in starts]
        ax.bar(xs + (k - 1) * w, m, w, color=colors[mode], label=f"{mode}: first 10 imagined places")
    al = [runs.loc[runs["start_area"] == s, "alias_in_room"].mean() for s in starts]
    ax.bar(xs + w, al, w, color=colors["alias"], label="demonstration events matching e_1")
    ax.set_xticks(xs, starts)
    ax.set_ylim(0, 1.25)
    ax.set_ylabel("share in the start room")
    ax.legend(loc="upper left", frameon=False, fontsize=style.SMALL_SIZE)
    ax.set_title("start coherence and aliasing")
    for k, mode in enumerate(("overt", "covert")):
        v = [runs.loc[(runs["start_area"] == s) & (runs["mode"] == mode), "jumps"].to_numpy(float) for s in starts]
        bp = bx.boxplot(v, positions=xs + (k - 0.5) * 0.35, widths=0.3, patch_artist=True, showfliers=False)
        for b in bp["boxes"]:
            b.set_facecolor(colors[mode])
    bx.set_xticks(xs, starts)
    bx.set_ylabel(f"imagined-place jumps > {coherence.COHERENT_JUMP_M:g} m per run")
    bx.set_title("jumps (boxes: overt blue, covert orange)")
    for k, (mode, col, hatch) in enumerate((("overt", "exit_path_s", ""), ("covert", "exit_path_s", ""),
                                           ("covert", "exit_place_s", "//"))):
        v = [runs.loc[(runs["start_area"] == s) & (runs["mode"] == mode), col].median() for s in starts]
        cx.bar(xs + (k - 1) * w, v, w, color=colors[mode], hatch=hatch,
               label=f"{mode}, {'path' if col == 'exit_path_s' else 'imagined place'}")
    cx.set_xticks(xs, starts)
    cx.set_ylabel("start-room exit (s, median)")
    cx.legend(loc="upper right", frameon=False, fontsize=style.SMALL_SIZE)
    cx.set_title(f"start-room exit (storage, paper: {paper.STORAGE_EXIT_S['overt']:g} s overt, "
                 f"{paper.STORAGE_EXIT_S['covert']:g} s covert)", fontsize=style.SMALL_SIZE + 2)
    fig.suptitle("Diagnostic: covert coherence per start (analysis/coherence.py; ours)")
    return style.save(fig, Path(out_dir) / FILENAME)


if __name__ == "__main__":
    raise SystemExit(common.main(draw, __doc__))
