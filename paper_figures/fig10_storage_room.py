"""Figure 10: the storage-room distortion (storage->TV): overt and covert paths, matching
hypotheses over time with the time of exit from the storage room, and the prediction error δ
in the room against the rest of the path.

    python paper_figures/fig10_storage_room.py --db DIR/log.duckdb --out DIR/figures
"""

from __future__ import annotations

import sys
from pathlib import Path

if __name__ == "__main__" and not __package__:  # run as a script: import this checkout
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from analysis import data, paper  # noqa: E402
from analysis.results import p_text  # noqa: E402
from paper_figures import common, style  # noqa: E402
from paper_figures.fig04_environment import draw_plan  # noqa: E402

FILENAME = "fig10_storage_room.png"
MODE_COLOR = {"overt": "#333333", "covert": "#CC79A7"}  # modes, not contexts: neutral and reddish purple
ROOM_FACE = "#fbe3b5"
PLACE_COLOR = "#0072B2"  # blue: the imagined places, apart from both modes' paths
SMALL = style.SMALL_SIZE * style.DENSE  # legible at the report's width


def draw(con_or_db_path, out_dir) -> Path:
    with common.connection(con_or_db_path) as con:
        return render(frames(common.Log(con)), out_dir)


def frames(log) -> dict:
    """What Figure 10 shows: analysis.distortions.storage_room and the floor plan with its rooms."""
    return {"result": log.storage(), "plan": data.rooms_plan(log.plan())[0]}


#: margins and gaps (figure fractions): room for the title, the panels' titles and labels, and between
#: the right panels for the legend below the matching panel; the panels as large as constrained
#: layout made them
LAYOUT = {"left": 0.062, "right": 0.997, "bottom": 0.068, "top": 0.926, "wspace": 0.137, "hspace": 0.53}


def render(f: dict, out_dir) -> Path:
    """Figure 10 from ``frames``' result alone."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Polygon
    res, plan = f["result"], f["plan"]
    with style.context(style.DENSE):
        fig = style.figure(12.0, 7.4, fixed=LAYOUT)
        gs = fig.add_gridspec(2, 2, width_ratios=[1.1, 1.0])
        am, an, ad = fig.add_subplot(gs[:, 0]), fig.add_subplot(gs[0, 1]), fig.add_subplot(gs[1, 1])
        room = res.get("room")
        if room in plan.rooms:
            am.add_patch(Polygon(plan.rooms[room].polygon, closed=True, fc=ROOM_FACE, ec="none", zorder=0))
        draw_plan(am, plan, area_names=False)
        common.map_axes(am, plan, pad=1.0)
        style.suptitle(fig, f"Figure 10: {res.get('condition', '').replace('-', ' → ')}, distortion in the {room} "
                       "room (shaded)")
        if not res.get("available"):
            common.note(am, f"not available: {res.get('note')}")
            for ax in (an, ad):
                common.empty(ax, f"not available: {res.get('note')}")
            return style.save(fig, Path(out_dir) / FILENAME)
        st = res["steps"]
        for _tid, g in st.groupby("trial_id", sort=True):
            mode = g["mode"].iloc[0]
            am.plot(g["x"], g["y"], color=MODE_COLOR[mode], lw=0.7, alpha=0.6, ls=style.MODE_STYLES[mode], zorder=5)
            if mode == "covert" and "place_x" in g:
                common.place_track(am, g, PLACE_COLOR, zorder=4, ms=1.5, alpha=0.35)
        n = res["n_runs"]
        am.legend(handles=[Line2D([], [], color=MODE_COLOR[m], ls=style.MODE_STYLES[m],
                                  label=f"{m} ({n.get(m, 0)} runs; {'true' if m == 'overt' else 'dead-reckoned'} path)")
                           for m in ("overt", "covert")] +
                  [Line2D([], [], color=PLACE_COLOR, **common.PLACE_MARKER, label="covert imagined places")],
                  loc="upper left", frameon=True, fontsize=SMALL)
        am.set_title("paths")
        # matching hypotheses over time
        mt = res["matching"]
        ex = res["exits"]
        for mode in ("overt", "covert"):
            g = mt[mt["mode"] == mode]
            if not len(g):
                continue
            c = MODE_COLOR[mode]
            an.fill_between(g["bin"], g["q25"], g["q75"], color=c, alpha=0.15, lw=0)
            an.plot(g["bin"], g["mean"], color=c, ls=style.MODE_STYLES[mode], lw=1.4, label=f"{mode}: mean, quartile band")
            e = ex[ex["mode"] == mode]["exit_s"].dropna()
            if len(e):  # named in the legend: a label beside the line would cross the curves
                an.axvline(e.median(), color=c, ls=":", lw=1.2, label=f"{mode}: median exit {e.median():.1f} s")
        an.set_yscale("symlog", linthresh=10)
        an.set_ylim(bottom=0)
        an.set_xlabel("time [s]")
        an.set_ylabel("matching hypotheses [count]")
        an.set_title("matching hypotheses; dotted: exit from the room")
        an.legend(loc="upper center", bbox_to_anchor=(0.5, -0.2), fontsize=SMALL, ncols=2, frameon=False)
        # δ in the room against elsewhere
        tests = res["tests"].set_index("mode")
        pos, vals, cols, labels = [], [], [], []
        for k, mode in enumerate(("overt", "covert")):
            g = st[(st["mode"] == mode)].dropna(subset=["delta"])
            for j, (inside, name) in enumerate(((True, "in room"), (False, "elsewhere"))):
                v = g.loc[g["in_room"] == inside, "delta"].to_numpy()
                if len(v):
                    pos.append(k * 3.0 + j * 1.3)
                    vals.append(v)
                    cols.append(MODE_COLOR[mode])
                    labels.append(f"{mode}\n{name}")
            if mode in tests.index:
                t = tests.loc[mode]
                ref = paper.STORAGE_DELTA_P.get(mode, ("", np.nan))
                way = "larger" if t["delta_in"] > t["delta_out"] else "smaller"
                ad.text(k * 3.0 + 0.65, 0.98, f"{way} in the room\npaired p = {p_text(t['paired_p'])} ({int(t['runs_paired'])} runs)\n"
                        f"Welch p = {p_text(t['welch_p'])} (steps)\npaper: p {ref[0]} {ref[1]}"
                        f"{' (larger)' if ref[0] == '<' else ''}",
                        ha="center", va="top", fontsize=SMALL, transform=ad.get_xaxis_transform())
        if vals:
            bp = ad.boxplot(vals, positions=pos, widths=0.7, patch_artist=True, showfliers=False,
                            medianprops=dict(color="black"))
            for b, c in zip(bp["boxes"], cols):
                b.set(facecolor=c, alpha=0.35)
            for p, v in zip(pos, vals):
                ad.plot([p], [v.mean()], "D", color="black", ms=3.5, zorder=5)
            ad.set_xticks(pos, labels)
        else:
            common.note(ad, "no prediction errors logged for these runs")
        ad.set_ylim(-0.02, 1.25)  # room above the boxes for the tests' text
        ad.set_ylabel("prediction error δ [0–1]")
        ad.set_title("δ of the most confident context (◆ mean)")
        return style.save(fig, Path(out_dir) / FILENAME)


if __name__ == "__main__":
    raise SystemExit(common.main(draw, __doc__))
