"""The sweep report's section "Where PSL and replay differ" (docs/perturbations.md).

Reads only what ``sweep/report.py`` read from ``sweep.duckdb`` (``sweep_points`` and
``point_trials``, the points' own trials rows). For a grid with both learners: per perturbation
axis and level, each learner's overt outcomes and covert place-correct rate with stratified
bootstrap intervals (strata: the nine conditions; runs: every seed's repetitions), the
interquartile mean of the per-(seed, condition) overt-correct rates, rliable's probability of
improvement P(PSL > kNN), and the paired tests with the seed as the unit (issue 30): the
Cochran-Mantel-Haenszel test stratified by seed, Holm-adjusted over every level of the report,
the difference in overt-correct rate with a cluster (seed) bootstrap interval, and "no
difference" only by equivalence within ± EQUIVALENCE; McNemar on trials pooled over seeds is
kept for reference. Per condition (the nine × learner): overt-correct rates with cluster
intervals.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from analysis import paired as P
from analysis.metrics import OUTCOMES
from psl_repro.learner import LEARNERS as LEARNER_NAMES
from psl_repro.outcomes import Outcome
from psl_repro.sweep.grid import format_value

#: grid keys that perturb the test trials or the training set, in the report's order
AXES = ("start_jitter_xy", "start_jitter_theta", "laser_noise", "laser_dropout", "drive_bias", "drive_noise",
        "move_obstacles", "demos_per_behavior")
LEARNERS = LEARNER_NAMES  # PSL first: P(PSL > kNN)
PAIRED = ("psl", "knn")  # the pair the section compares; a grid may add gru (docs/perturbations.md)
COLORS = {"psl": "tab:blue", "knn": "tab:orange", "gru": "tab:green"}
#: Equivalence margin of the learners' overt-correct rates (the claims' share margin, ours).
EQUIVALENCE = 0.10
ALPHA = 0.05


def applies(points: pd.DataFrame) -> bool:
    fin = points[points["status"] == "finished"]
    return "learner" in fin and set(PAIRED) <= set(fin["learner"])


def _present(g: pd.DataFrame) -> list[str]:
    """The grid's learners in LEARNERS order (PSL and kNN always, the GRU when it ran)."""
    have = set(g["learner"])
    return [x for x in LEARNERS if x in have or x in PAIRED]


def axes_of(keys: list[str], grid: dict) -> list[tuple[str, list[str]]]:
    """(axis name, the keys whose values make its level): each swept perturbation key alone; a
    grid that sweeps none is one level of the perturbation keys it sets ("combined")."""
    pk = [k for k in AXES if k in keys]
    swept = [k for k in pk if len(grid["grid"][k]) > 1]
    if swept:
        return [(k, [k]) for k in swept]
    return [("combined", pk)] if pk else [("as set", [])]


def level_label(keys: list[str], values) -> str:
    return ", ".join(f"{k} = {format_value(v)}" for k, v in zip(keys, values)) or "defaults"


def _by_condition(tr: pd.DataFrame, col: str, value: str) -> dict[str, np.ndarray]:
    return {c: (g[col] == value).to_numpy(float) for c, g in tr.groupby("condition", sort=True)}


def _cells(tr: pd.DataFrame, value: str = Outcome.CORRECT) -> dict[str, np.ndarray]:
    """Per condition: the overt-correct rate of each seed (the runs of rliable's tasks)."""
    return {c: g.groupby("seed_point")["outcome"].apply(lambda s: float((s == value).mean())).to_numpy()
            for c, g in tr.groupby("condition", sort=True)}


def level_rows(trials: pd.DataFrame, points: pd.DataFrame, axis_keys: list[str]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(per level and learner: rates with intervals and the IQM; per level: PSL against kNN)."""
    fin = points[points["status"] == "finished"]
    cols = ["point_id", "learner", "seed"] + axis_keys
    tr = trials.merge(fin[cols].rename(columns={"seed": "seed_point"}), on="point_id", how="inner")
    groups = tr.groupby(axis_keys, sort=True, dropna=False) if axis_keys else [((), tr)]
    rates, pairs = [], []
    for lv, g in groups:
        lv = lv if isinstance(lv, tuple) else (lv,)
        label = level_label(axis_keys, lv)
        x = float(lv[0]) if len(lv) == 1 else np.nan
        ov = {}
        for learner in _present(tr):
            h = g[g["learner"] == learner]
            o, cv = h[h["mode"] == "overt"], h[h["mode"] == "covert"]
            row = {"level": label, "x": x, "learner": learner, "seeds": h["seed_point"].nunique(), "overt trials": len(o)}
            for out in OUTCOMES:
                row[out] = P.stratified_bootstrap(_by_condition(o, "outcome", out), P.pooled_mean) if len(o) else None
            row["covert place correct"] = (P.stratified_bootstrap(_by_condition(cv, "place_outcome", Outcome.CORRECT),
                                                                  P.pooled_mean) if len(cv) else None)
            row["IQM overt correct"] = P.stratified_bootstrap(_cells(o), P.iqm_of_strata) if len(o) else None
            rates.append(row)
            ov[learner] = o
        a, b = ov["psl"], ov["knn"]
        if len(a) and len(b):
            m = a.merge(b, on=["seed_point", "trial_id"], suffixes=("_psl", "_knn"))
            mc = P.mcnemar(m["outcome_psl"] == Outcome.CORRECT, m["outcome_knn"] == Outcome.CORRECT)
            # reaching some goal (correct or another): the learners differ most in how often they fail outright
            reached = P.mcnemar(m["outcome_psl"] != Outcome.FAILED, m["outcome_knn"] != Outcome.FAILED)
            poi = P.probability_of_improvement(_cells(a), _cells(b))
            by_seed = {s: g for s, g in m.groupby("seed_point", sort=True)}
            tables = [(int((g["outcome_psl"] == Outcome.CORRECT).sum()), int((g["outcome_psl"] != Outcome.CORRECT).sum()),
                       int((g["outcome_knn"] == Outcome.CORRECT).sum()), int((g["outcome_knn"] != Outcome.CORRECT).sum()))
                      for g in by_seed.values()]
            ca = {s: (g["outcome_psl"] == Outcome.CORRECT).to_numpy(float) for s, g in by_seed.items()}
            cb = {s: (g["outcome_knn"] == Outcome.CORRECT).to_numpy(float) for s, g in by_seed.items()}
            diff = P.cluster_difference(ca, cb, name=f"differ/{label}")
            diff90 = P.cluster_difference(ca, cb, level=1 - 2 * ALPHA, name=f"differ/{label}")
            pairs.append({"level": label, "x": x, "pairs": mc.n, "poi": poi, "mcnemar": mc, "mcnemar_reached": reached,
                          "mh": P.mantel_haenszel(tables), "diff": diff, "diff90": diff90, "seeds": len(by_seed)})
    return pd.DataFrame(rates), pd.DataFrame(pairs)


def _ci(r) -> str:
    if r is None or np.isnan(r.estimate):
        return "–"
    return f"{100 * r.estimate:.0f} % [{100 * r.lo:.0f}, {100 * r.hi:.0f}]"


def _p(x: float) -> str:
    return "–" if np.isnan(x) else (f"{x:.2g}" if x >= 1e-4 else "< 0.0001")


def rates_table(rates: pd.DataFrame) -> pd.DataFrame:
    return pd.DataFrame({
        "level": rates["level"], "learner": rates["learner"], "seeds": rates["seeds"],
        "overt trials": rates["overt trials"],
        "overt correct": rates[Outcome.CORRECT].map(_ci), "overt other goal": rates[Outcome.WRONG_GOAL].map(_ci),
        "overt failed": rates[Outcome.FAILED].map(_ci), "covert place correct": rates["covert place correct"].map(_ci),
        "IQM overt correct (seed × condition)": rates["IQM overt correct"].map(_ci)})


def verdict(p_holm: float, diff, diff90, margin: float = EQUIVALENCE) -> str:
    """PSL against kNN at one level: better (Holm-adjusted stratified p < ALPHA, by the sign of the
    difference), equivalent (the 1 − 2α cluster interval of the difference inside ± margin), or
    not shown; never "as good as" from a large p alone."""
    if np.isnan(p_holm) or diff is None or np.isnan(diff.estimate):
        return "–"
    if p_holm < ALPHA:
        return "PSL better" if diff.estimate > 0 else "kNN better"
    if not np.isnan(diff90.lo) and -margin < diff90.lo and diff90.hi < margin:
        return f"equivalent within ±{100 * margin:.0f} points"
    return "not shown"


def adjust(pairs: pd.DataFrame) -> pd.DataFrame:
    """Holm over the levels of ``pairs`` (one family: every level of the report), and the verdicts."""
    if not len(pairs):
        return pairs
    out = pairs.copy()
    out["p_holm"] = P.holm([m.p for m in out["mh"]])
    out["verdict"] = [verdict(p, d, d90) for p, d, d90 in zip(out["p_holm"], out["diff"], out["diff90"])]
    return out


def _pp(r) -> str:
    if r is None or np.isnan(r.estimate):
        return "–"
    if np.isnan(r.lo):
        return f"{100 * r.estimate:+.0f}"
    return f"{100 * r.estimate:+.0f} [{100 * r.lo:+.0f}, {100 * r.hi:+.0f}]"


def pairs_table(pairs: pd.DataFrame) -> pd.DataFrame:
    if "p_holm" not in pairs:
        pairs = adjust(pairs)
    return pd.DataFrame({
        "level": pairs["level"], "paired overt trials": pairs["pairs"], "seeds": pairs["seeds"],
        "PSL − kNN overt correct (points, 95 % seed-cluster interval)": pairs["diff"].map(_pp),
        "CMH p (seeds as strata)": pairs["mh"].map(lambda m: _p(m.p)),
        "CMH p, Holm": pairs["p_holm"].map(_p),
        "verdict": pairs["verdict"],
        "P(PSL > kNN)": pairs["poi"].map(lambda r: "–" if np.isnan(r.estimate) else
                                         f"{r.estimate:.2f} [{r.lo:.2f}, {r.hi:.2f}]"),
        "PSL only correct": pairs["mcnemar"].map(lambda m: m.a_only),
        "kNN only correct": pairs["mcnemar"].map(lambda m: m.b_only),
        "McNemar p, trials pooled (for reference)": pairs["mcnemar"].map(lambda m: _p(m.p_exact)),
        "PSL only reached a goal": pairs["mcnemar_reached"].map(lambda m: m.a_only),
        "kNN only reached a goal": pairs["mcnemar_reached"].map(lambda m: m.b_only),
        "McNemar p, reached (exact)": pairs["mcnemar_reached"].map(lambda m: _p(m.p_exact))})


def condition_table(trials: pd.DataFrame, points: pd.DataFrame, axis_keys: list[str]) -> tuple[str, pd.DataFrame]:
    """The nine conditions × learner at the axis's first level (its lowest, as run or off):
    overt-correct rates and PSL − kNN, each with a cluster (seed) bootstrap interval."""
    fin = points[points["status"] == "finished"]
    tr = trials.merge(fin[["point_id", "learner", "seed"] + axis_keys].rename(columns={"seed": "seed_point"}),
                      on="point_id", how="inner")
    tr = tr[tr["mode"] == "overt"]
    if axis_keys and len(tr):
        first = tr[axis_keys].drop_duplicates().sort_values(axis_keys).iloc[0]
        for k in axis_keys:
            tr = tr[tr[k] == first[k]]
        label = level_label(axis_keys, [first[k] for k in axis_keys])
    else:
        label = "defaults"
    rows = []
    for c, g in tr.groupby("condition", sort=True):
        by = {lr: {s: (h["outcome"] == Outcome.CORRECT).to_numpy(float) for s, h in g[g["learner"] == lr].groupby("seed_point")}
              for lr in LEARNERS}
        row = {"condition": c}
        for lr in LEARNERS:
            row[f"{lr} overt correct"] = _ci(P.cluster_rate(by[lr], name=f"differ/cond/{c}/{lr}"))
        row["PSL − kNN (points)"] = _pp(P.cluster_difference(by["psl"], by["knn"], name=f"differ/cond/{c}"))
        row["seeds"] = len(set(by["psl"]) & set(by["knn"]))
        rows.append(row)
    return label, pd.DataFrame(rows)


def figure(rates: pd.DataFrame, axis: str, path: Path) -> Path:
    """Success against the level, a line per learner, the bootstrap intervals as bands."""
    from matplotlib.figure import Figure  # no pyplot: nothing global to close

    from psl_repro import atomic

    fig = Figure(figsize=(10, 3.6))
    axes = fig.subplots(1, 2, sharey=True)
    numeric = rates["x"].notna().all()
    labels = list(dict.fromkeys(rates["level"]))
    for ax, (col, title) in zip(axes, ((Outcome.CORRECT, "overt correct"), ("covert place correct", "covert place correct"))):
        for learner in [x for x in LEARNERS if x in set(rates["learner"])]:
            r = rates[rates["learner"] == learner]
            xs = r["x"].to_numpy(float) if numeric else np.array([labels.index(v) for v in r["level"]], float)
            est = np.array([np.nan if c is None else c.estimate for c in r[col]])
            lo = np.array([np.nan if c is None else c.lo for c in r[col]])
            hi = np.array([np.nan if c is None else c.hi for c in r[col]])
            o = np.argsort(xs)
            ax.plot(xs[o], est[o], "-o", color=COLORS[learner], label=learner)
            ax.fill_between(xs[o], lo[o], hi[o], color=COLORS[learner], alpha=0.2)
        ax.set_title(f"{title} (95 % stratified bootstrap band)", fontsize=9)
        ax.set_xlabel(axis)
        if not numeric:
            ax.set_xticks(range(len(labels)), labels, fontsize=7)
        ax.set_ylim(-0.03, 1.03)
    axes[0].set_ylabel("fraction of trials")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    atomic.save_figure(fig, path, dpi=110)
    return path


def section(d, points: pd.DataFrame, trials: pd.DataFrame, keys: list[str], grid: dict, figdir: Path) -> None:
    """Append the section to report ``d`` (nothing when the grid does not hold both learners)."""
    if not applies(points) or not len(trials):
        return
    d.h(2, "Where PSL and replay differ")
    d.p("PSL against the nearest-neighbour baseline (docs/baselines.md) under the perturbations of the test trials "
        "(docs/perturbations.md). Both learners run the same trials: same seeds, same perturbation draws, so the "
        "overt outcomes pair by seed and trial. Intervals: 95 % percentile, stratified bootstrap "
        f"({P.N_RESAMPLES} resamples, seed {P.DEFAULT_SEED}) with the nine conditions as strata and every seed's "
        "repetitions as runs. IQM: the interquartile mean of the per-(seed, condition) overt-correct rates. "
        "P(PSL > kNN): rliable's probability of improvement on those rates, conditions as tasks. The seed is the "
        "unit of the tests (the demonstrations and training differ between seeds, not between a seed's trials): "
        "**CMH**, the Cochran-Mantel-Haenszel test of PSL correct against kNN correct with the seeds as strata, its p "
        "**Holm**-adjusted over every level in this report (one family); the difference of the overt-correct rates "
        "with a 95 % cluster bootstrap interval (seeds resampled whole, generators from `psl_repro/seeding.py`). "
        f"**Verdict**: a learner is better when the Holm p < {ALPHA:g}; equivalent only when the 90 % cluster interval "
        f"lies within ±{100 * EQUIVALENCE:.0f} points (TOST at {ALPHA:g}); otherwise not shown, never \"as good as\" "
        "from a large p. McNemar on the trials pooled over seeds (as if independent) is kept for reference, with the "
        "trials only one learner reached a goal in (analysis/paired.py).")
    done = [(axis, axis_keys, *level_rows(trials, points, axis_keys)) for axis, axis_keys in axes_of(keys, grid)]
    allp = adjust(pd.concat([p.assign(_axis=axis) for axis, _, _, p in done if len(p)], ignore_index=True)) \
        if any(len(p) for *_, p in done) else pd.DataFrame()
    for axis, axis_keys, rates, pairs in done:
        d.h(3, axis)
        d.table(rates_table(rates))
        if len(pairs):
            d.table(pairs_table(allp[allp["_axis"] == axis]))
        label, ct = condition_table(trials, points, axis_keys)
        if len(ct):
            d.p(f"Per condition at {label} (overt runs; intervals: 95 % cluster bootstrap over seeds):")
            d.table(ct)
        d.img(figure(rates, axis, figdir / f"sweep_differ_{axis.replace(' ', '_')}.png"),
              f"Success against {axis}: a line per learner, 95 % stratified bootstrap bands.")
