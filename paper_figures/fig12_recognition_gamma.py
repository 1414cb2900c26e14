"""Figure 12 (not in the paper; issue 21): δ and γ per context over time while a held-out
demonstration is shown, one per behaviour, in the style of Figure 6 (``recognize`` results).

    python paper_figures/fig12_recognition_gamma.py --db DIR/log.duckdb --out DIR/figures
"""

from __future__ import annotations

import sys
from pathlib import Path

if __name__ == "__main__" and not __package__:  # run as a script: import this checkout
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


from analysis import recognition as R  # noqa: E402
from paper_figures import common, style  # noqa: E402

FILENAME = "fig12_recognition_gamma.png"
SMOOTH_S = 1.0


def examples(st):
    """Per behaviour, the held-out stream of median time to recognition (never: last)."""
    out = []
    for truth, g in st[st["kind"] == "holdout"].groupby("truth", sort=True):
        g = g.assign(f=g["recognition_fraction"].fillna(2.0)).sort_values(["f", "stream_id"])
        out.append(g.iloc[(len(g) - 1) // 2])
    return out


def draw(con_or_db_path, out_dir) -> Path:
    with common.connection(con_or_db_path) as con:
        return render(frames(common.Log(con)), out_dir)


def frames(log) -> dict:
    """What Figure 12 shows, read from the log: the newest recognize run, its example streams and
    their signals."""
    con = log.con
    runs = R.latest(con)
    if not len(runs):
        raise ValueError("the log holds no recognize results (python -m psl_repro recognize --db LOG)")
    run = runs.iloc[0]  # psl before knn
    sigma = float(run["best_sigma"])
    st = R.streams(con, [run["recognition_id"]])
    st = st[(st["sigma"] == sigma)]
    ex = examples(st)
    sig = R.signals(con, run["recognition_id"], sigma, [e["stream_id"] for e in ex])
    return {"run": run, "sigma": sigma, "examples": ex, "plan": log.plan(), "signals": sig,
            "step_seconds": log.step_seconds()}


def render(f: dict, out_dir) -> Path:
    """Figure 12 from ``frames``' result alone."""
    from matplotlib.lines import Line2D
    run, sigma, ex, plan, sig, step = (f[k] for k in ("run", "sigma", "examples", "plan", "signals", "step_seconds"))
    with style.context():
        fig = style.figure(4.0 * max(1, len(ex)), 5.8)
        axes = fig.subplots(2, max(1, len(ex)), sharex="col", squeeze=False)
        contexts = sorted(sig["context"].unique())
        for j, e in enumerate(ex):
            ad, ag = axes[0, j], axes[1, j]
            g0 = sig[sig["stream_id"] == e["stream_id"]]
            for c in contexts:
                g = g0[g0["context"] == c]
                t = g["step"] * step
                col = style.context_color(c, plan.contexts)
                w = 3.0 if c == e["truth"] else 1.4
                ad.plot(t, g["delta"], color=col, lw=0.4, alpha=0.35)
                ad.plot(t, g["delta"].rolling(int(SMOOTH_S / step), min_periods=1).mean(), color=col, lw=w * 0.6)
                ag.plot(t, g["gamma"], color=col, lw=w * 0.6)
            if e["recognition_s"] == e["recognition_s"]:
                for ax in (ad, ag):
                    ax.axvline(e["recognition_s"], color="black", lw=0.8, ls=":")
            rec = ("never recognised" if e["recognition_s"] != e["recognition_s"] else
                   f"recognised at {e['recognition_s']:.1f} s ({100 * e['recognition_fraction']:.0f} %)")
            ad.set_title(f"demo {int(e['demo_id'])} ({e['truth']}): {rec}", fontsize=9)
            ad.set_ylim(-0.02, 1.05)
            ag.set_ylim(-0.02, 1.05)
            ad.set_ylabel("prediction error δ [0–1]")
            ag.set_ylabel("confidence γ [0–1]")
            ag.set_xlabel("time [s]")
        handles = [Line2D([], [], color=style.context_color(c, plan.contexts), lw=2, label=c) for c in contexts]
        handles.append(Line2D([], [], color="black", lw=0.8, ls=":", label="recognised (largest γ stays right)"))
        fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), frameon=False)
        fig.suptitle(f"Figure 12: held-out demonstrations ({run['learner']}, trained on the other "
                     f"{int(run['n_holdout']) - 1}), δ per context (thick: {SMOOTH_S:g} s mean) and γ (eq. 15, "
                     f"σ = {sigma:g}); thick: the true behaviour")
        return style.save(fig, Path(out_dir) / FILENAME)


if __name__ == "__main__":
    raise SystemExit(common.main(draw, __doc__))
