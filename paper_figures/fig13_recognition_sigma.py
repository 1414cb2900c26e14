"""Figure 13 (not in the paper; issue 21): recognition of held-out demonstrations against the
width σ of eq. 15, per learner (``recognize`` results).

    python paper_figures/fig13_recognition_sigma.py --db DIR/log.duckdb --out DIR/figures
"""

from __future__ import annotations

import sys
from pathlib import Path

if __name__ == "__main__" and not __package__:  # run as a script: import this checkout
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from analysis import recognition as R  # noqa: E402
from paper_figures import common, style  # noqa: E402

FILENAME = "fig13_recognition_sigma.png"
PANELS = (("final accuracy", "final accuracy (largest γ at the end right)"),
          ("steps right", "share of steps with the largest γ right"),
          ("median time to recognition", "median time to recognition\n(share of the demonstration; never: 1)"))


def draw(con_or_db_path, out_dir) -> Path:
    with common.connection(con_or_db_path) as con:
        return render(frames(common.Log(con)), out_dir)


def frames(log) -> dict:
    """What Figure 13 shows: recognition against σ per learner (analysis.recognition.sigma_table)."""
    runs = R.latest(log.con)
    if not len(runs):
        raise ValueError("the log holds no recognize results (python -m psl_repro recognize --db LOG)")
    return {"table": R.sigma_table(runs, R.streams(log.con, runs["recognition_id"]))}


def render(f: dict, out_dir) -> Path:
    """Figure 13 from ``frames``' result alone."""
    tab = f["table"]
    with style.context():
        fig = style.figure(11.0, 3.8)
        axes = fig.subplots(1, len(PANELS), squeeze=False)[0]
        for ax, (col, label) in zip(axes, PANELS):
            for k, (learner, g) in enumerate(tab.groupby("learner", sort=False)):
                color = style.context_color(f"learner {learner}", ())
                ax.plot(g["σ"], g[col], marker="o", color=color, label=learner)
                best = g[g["best"]]
                ax.plot(best["σ"], best[col], marker="*", ms=14, color=color, ls="none")
            ax.set_xscale("log")
            ax.set_xticks(sorted(tab["σ"].unique()), [f"{v:g}" for v in sorted(tab["σ"].unique())])
            ax.minorticks_off()
            ax.set_xlabel("σ (eq. 15)")
            ax.set_ylabel(label)
            ax.set_ylim(-0.03, 1.03)
            if col == "median time to recognition":
                ax.axhline(0.4, color="grey", lw=0.8, ls="--")  # the target (docs/recognition.md)
        axes[0].legend(frameon=False)
        fig.suptitle("Figure 13: held-out demonstrations (leave-one-out) against σ; star: the best σ; dashed: 40 %")
        return style.save(fig, Path(out_dir) / FILENAME)


if __name__ == "__main__":
    raise SystemExit(common.main(draw, __doc__))
