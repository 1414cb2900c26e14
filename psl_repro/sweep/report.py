"""``DIR/sweep.md`` and ``DIR/sweep.html``: a sweep's results, read from ``sweep.duckdb`` only.

Per point: goal-reach rates with bootstrap intervals. Across seeds: the mean and the
seed-to-seed spread of each headline number beside the paper's. Per swept parameter: the
rates against the parameter, and an "ablations" table with a sentence on what each variant
changes.
"""

from __future__ import annotations

import json
from pathlib import Path

import duckdb
import numpy as np
import pandas as pd

from analysis import metrics, paper
from psl_repro import atomic
from psl_repro.sweep import differ
from psl_repro.sweep.grid import GRID_KEYS, format_value

#: Judged rate groups: (column prefix, label, the paper's mode). Overt runs by their true path;
#: covert runs by the dead-reckoned path and by the imagined place (the judgement closest to
#: the paper's by-eye method, Section 7; see the run report).
PANELS = (("overt", "overt", "overt"), ("covert", "covert (path)", "covert"),
          ("covert_place", "covert (place)", "covert"))
#: Headline numbers of one run: (column, label, paper value or None).
RATES = tuple((f"{c}_{o}", f"{lab} {o.replace('_', ' ')}", paper.GOAL_RATES[m][o])
              for c, lab, m in PANELS for o in metrics.OUTCOMES)
HEADLINES = RATES + (("time_p", "t-test p (times; covert by path)", None),
                     ("time_p_place", "t-test p (times; covert by place)", None))

#: What each ablation variant changes (shown in the ablations section).
VARIANT_NOTES = {
    "confidence": "`squared` is the reference implementation's confidence (hits / (hits + misses))²; `linear` is "
                  "the paper's eq. 7, the unsquared ratio.",
    "selection": "`roulette` draws one matching hypothesis in proportion to its power (probabilistic "
                 "defuzzification, Section 4.1); `max` always takes the most powerful one (eq. 9).",
    "overt_history": "`events` gives PSL the full events (command and laser) in overt runs, as the paper "
                     "describes; `sensors` gives it the laser part only, as the reference implementation does.",
    "fallback": "what drives an overt robot while PSL predicts nothing: `search` turns on the spot to look for a "
                "demonstrated view, `straight` goes straight on with obstacle avoidance (docs/world.md).",
    "overt_first_event": "the first event of an overt run: `no_command` has no motor part, e_1 = (∅, y_1) as "
                         "Section 4.3 writes for covert runs; `at_rest` carries the zero command of a robot "
                         "standing still.",
    "lam_other": "λ of the contexts other than the goal's: 0 means no mixing of contexts, 0.1 the paper's setting, "
                 "1 equal weight for every context.",
    "learner": "`psl` is Predictive Sequence Learning; `knn` is behaviour cloning by nearest neighbour on the same "
               "events and widths (docs/baselines.md): how much of the result is plain replay of the closest "
               "demonstrated state.",
    "laser_width": "ε, the membership width of a laser sector (1.6 m in the paper): how far a percept may be from a "
                   "stored one and still match.",
    "alpha_hat": "α̂, the match threshold of Section 4.2 (0.9 in the paper).",
    "train_skip": "events after e_1 of each demonstration not taught as targets: 20 in the reference trainer "
                  "(the paper profile), 0 in the paper's text (docs/psl.md).",
    "train_order": "order of the demonstrations in an epoch: `rounds`, one of every behaviour per round, as the "
                   "reference trainer did (the paper profile), or `shuffled`, all 12 in random order as Section 5 "
                   "describes it (docs/psl.md).",
    "parent_choice": "which qualifying hypothesis training extends: `last`, the authors' trainer's (the paper "
                     "profile: the last in their match order, longest, then last in depth-first order, newest), or "
                     "`best` (ours before: longest, then highest α, C~, lowest id; docs/psl.md, row 14).",
    "start_jitter_xy": "start position jitter (m, uniform in ± the value per axis; 0.15 as run by default), "
                       "docs/perturbations.md.",
    "start_jitter_theta": "start heading jitter (rad, uniform in ± the value; 10° = 0.1745 by default).",
    "laser_noise": "Gaussian laser range noise (sd, m; 0.01 by default) in the test trials.",
    "laser_dropout": "probability per scan and sector of a missing echo (the sector reads the maximum range).",
    "drive_bias": "one wheel this fraction faster and the other slower (side drawn per trial): a straight command "
                  "drives a curve.",
    "drive_noise": "per-step noise on each wheel's executed speed (sd, a fraction of the speed).",
    "move_obstacles": "each movable obstacle of the map displaced by up to this many metres per test trial.",
    "demos_per_behavior": "demonstrations per behaviour used for training (the first N of the 4 recorded).",
    "epochs": "training epochs (8 in the paper).",
    "repetitions": "runs per condition and mode (20 in the paper).",
}


def point_headlines(points: pd.DataFrame, trials: pd.DataFrame) -> pd.DataFrame:
    """One row per finished point: its grid values, trials, rates (with 95 % intervals), time-test p."""
    rows = []
    for _, p in points[points["status"] == "finished"].iterrows():
        tr = trials[trials["point_id"] == p["point_id"]]
        row = {"point_id": p["point_id"], "n": len(tr)}
        rates = metrics.goal_rates(tr, ("mode",))
        for _, r in rates.iterrows():
            for o in metrics.OUTCOMES:
                for suf in ("", "_lo", "_hi"):
                    row[f"{r['mode']}_{o}{suf}"] = r[f"{o}{suf}"]
        cv = tr[tr["mode"] == "covert"]
        if len(cv) and "place_outcome" in cv:
            r = metrics.goal_rates(cv, ("mode",), outcome="place_outcome").iloc[0]
            for o in metrics.OUTCOMES:
                for suf in ("", "_lo", "_hi"):
                    row[f"covert_place_{o}{suf}"] = r[f"{o}{suf}"]
        row["time_p"] = metrics.time_tests(tr)["student_p"] if len(tr) else np.nan
        row["time_p_place"] = (metrics.time_tests(tr, judgement="place")["student_p"]
                               if len(tr) and "place_outcome" in tr else np.nan)
        rows.append(row)
    cols = (["point_id", "n"] + [f"{c}{s}" for c, _, _ in RATES for s in ("", "_lo", "_hi")]
            + ["time_p", "time_p_place"])
    out = pd.DataFrame(rows).reindex(columns=cols)
    return points.merge(out, on="point_id", how="left")


def across_seeds(h: pd.DataFrame, keys: list[str]) -> pd.DataFrame:
    """Per variant (the non-seed grid values): mean, sd, min and max of each headline over seeds."""
    var = [k for k in keys if k != "seed"]
    fin = h[h["status"] == "finished"]
    groups = fin.groupby(var, sort=False) if var else [((), fin)]
    rows = []
    for key, g in groups:
        key = key if isinstance(key, tuple) else (key,)
        for col, label, ref in HEADLINES:
            x = g[col].dropna().to_numpy(float)
            rows.append({**dict(zip(var, key)), "number": label, "seeds": len(x),
                         "mean": x.mean() if len(x) else np.nan, "sd": x.std(ddof=1) if len(x) > 1 else np.nan,
                         "min": x.min() if len(x) else np.nan, "max": x.max() if len(x) else np.nan, "paper": ref})
    return pd.DataFrame(rows)


def _pct(x) -> str:
    return "–" if pd.isna(x) else f"{100 * x:.0f} %"


def _num(label: str, x) -> str:
    if label.startswith("t-test"):
        from analysis.results import p_text

        return p_text(x)
    return _pct(x)


def spread_table(s: pd.DataFrame, var: list[str]) -> pd.DataFrame:
    rows = []
    for _, r in s.iterrows():
        ref = r["paper"]
        inside = "–" if pd.isna(ref) or pd.isna(r["min"]) else ("yes" if r["min"] <= ref <= r["max"] else "no")
        rows.append({**{k: format_value(r[k]) for k in var}, "number": r["number"], "seeds": r["seeds"],
                     "mean": _num(r["number"], r["mean"]),
                     "sd": "–" if pd.isna(r["sd"]) else (f"{100 * r['sd']:.1f} pp" if not r["number"].startswith("t-test")
                                                         else f"{r['sd']:.2g}"),
                     "min – max": f"{_num(r['number'], r['min'])} – {_num(r['number'], r['max'])}",
                     "paper": "p < 0.005" if r["number"].startswith("t-test") else _pct(ref),
                     "paper inside min–max": inside})
    return pd.DataFrame(rows)


def ablation_table(h: pd.DataFrame, key: str) -> pd.DataFrame:
    """One row per value of ``key``: each headline's mean ± sd over the points holding that value."""
    rows = []
    fin = h[h["status"] == "finished"]
    for v, g in fin.groupby(key, sort=False):
        row = {key: format_value(v), "points": len(g)}
        for col, label, _ in HEADLINES:
            x = g[col].dropna().to_numpy(float)
            if label.startswith("t-test"):
                row[label.replace("t-test p", "p (median)")] = _num(label, np.median(x)) if len(x) else "–"
            else:
                sd = f" ± {100 * x.std(ddof=1):.0f}" if len(x) > 1 else ""
                row[label] = f"{100 * x.mean():.0f}{sd} %" if len(x) else "–"
        rows.append(row)
    ref = {"points": "paper"}
    for _, label, r in RATES:
        ref[label] = _pct(r)
    for _, label, _ in HEADLINES[len(RATES):]:
        ref[label.replace("t-test p", "p (median)")] = f"< {paper.TIME_TEST_P_BELOW}"
    return pd.DataFrame(rows + [{key: "paper", **ref}])


# ------------------------------------------------------------------ figures
def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def fig_point_rates(h: pd.DataFrame, path: Path) -> Path:
    plt = _plt()
    fin = h[h["status"] == "finished"].reset_index(drop=True)
    fig, axes = plt.subplots(1, len(PANELS), figsize=(15, 0.35 * len(fin) + 1.8), sharey=True, squeeze=False)
    y = np.arange(len(fin))
    for ax, (prefix, title, mode) in zip(axes[0], PANELS):
        for k, (o, color) in enumerate(zip(metrics.OUTCOMES, ("tab:green", "tab:orange", "tab:red"))):
            x, lo, hi = (fin[f"{prefix}_{o}{s}"].to_numpy(float) for s in ("", "_lo", "_hi"))
            err = np.vstack([np.nan_to_num(x - lo), np.nan_to_num(hi - x)])
            ax.errorbar(x, y + (k - 1) * 0.22, xerr=err, fmt="o", ms=4, color=color, label=o.replace("_", " "), capsize=2)
            ax.axvline(paper.GOAL_RATES[mode][o], color=color, ls=":", lw=1)
        ax.set_title(f"{title} (dotted: the paper)")
        ax.set_xlim(-0.03, 1.03)
        ax.set_xlabel("fraction of runs (95 % bootstrap interval)")
    axes[0][0].set_yticks(y, fin["point_id"], fontsize=7)
    axes[0][0].invert_yaxis()
    axes[0][-1].legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    atomic.save_figure(fig, path, dpi=110)
    plt.close(fig)
    return path


def fig_parameter(h: pd.DataFrame, key: str, path: Path) -> Path:
    plt = _plt()
    fin = h[h["status"] == "finished"]
    vals = list(dict.fromkeys(fin[key].tolist()))
    numeric = key in ("lam_other", "laser_width", "alpha_hat", "train_skip", "epochs", "repetitions") + differ.AXES
    xs = {v: (float(v) if numeric else i) for i, v in enumerate(vals)}
    fig, axes = plt.subplots(1, len(PANELS), figsize=(14, 3.6), sharey=True)
    for ax, (prefix, title, mode) in zip(axes, PANELS):
        for o, color in zip(metrics.OUTCOMES, ("tab:green", "tab:orange", "tab:red")):
            col = f"{prefix}_{o}"
            x = np.array([xs[v] for v in fin[key]])
            ax.plot(x, fin[col], ".", color=color, alpha=0.4)
            g = fin.groupby(key, sort=False)[col]
            m, sd = g.mean(), g.std(ddof=1)
            gx = np.array([xs[v] for v in m.index])
            order = np.argsort(gx)
            ax.errorbar(gx[order], m.to_numpy()[order], yerr=np.nan_to_num(sd.to_numpy()[order]), fmt="-o",
                        color=color, capsize=3, label=o.replace("_", " "))
            ax.axhline(paper.GOAL_RATES[mode][o], color=color, ls=":", lw=1)
        ax.set_title(f"{title}: mean ± sd over seeds\n(dots: points; dotted: the paper)", fontsize=9)
        ax.set_xlabel(key)
        if not numeric:
            ax.set_xticks(list(xs.values()), [format_value(v) for v in vals])
        ax.set_ylim(-0.03, 1.03)
    axes[0].set_ylabel("fraction of runs")
    axes[1].legend(fontsize=8)
    fig.tight_layout()
    atomic.save_figure(fig, path, dpi=110)
    plt.close(fig)
    return path


# ------------------------------------------------------------------ claims over seeds
def point_claims(out: Path, points: pd.DataFrame, stored: dict | None = None) -> tuple[pd.DataFrame, dict]:
    """The claims table (analysis.claims) of every finished point: a frame (point_id, key,
    claim, section, paper, verdict) and point_id -> its Claim objects. ``stored``: point_id ->
    the claims JSON its worker kept in ``point_claims`` (computed from the point's log there);
    a point without it is judged here from its own log."""
    from analysis import claims
    from psl_repro.eventlog import open_log

    stored = stored or {}
    finished = points.loc[points["status"] == "finished", ["point_id", "log_path"]]
    if any(stored.get(pid) is None for pid in finished["point_id"]):
        # judged here: the abbreviation's resemblance over every step is about ten times as fast
        # compiled, the same bits (docs/performance.md, Report)
        from psl_repro.trials import _compiled

        _compiled.load()
    rows, objs = [], {}
    for pid, rel in finished.itertuples(index=False):
        if stored.get(pid) is not None:
            objs[pid] = claims.from_json(stored[pid])
        else:
            con = open_log(Path(out) / rel, read_only=True)
            try:
                objs[pid] = claims.from_log(con)
            finally:
                con.close()
        for c in objs[pid]:
            rows.append({"point_id": pid, "key": c.key, "claim": c.claim, "section": c.section, "paper": c.paper,
                         "verdict": c.verdict})
    return pd.DataFrame(rows, columns=["point_id", "key", "claim", "section", "paper", "verdict"]), objs


def seed_level_tables(objs: dict, points: pd.DataFrame, var: list[str]) -> list[tuple[str, pd.DataFrame]]:
    """Per variant (the non-seed grid values): the claims table with the seed as the unit
    (analysis.claims.seed_table over the variant's points, keyed by their seed)."""
    from analysis import claims

    fin = points[(points["status"] == "finished") & points["point_id"].isin(list(objs))]
    groups = fin.groupby(var, sort=False, dropna=False) if var else [((), fin)]
    out = []
    for key, g in groups:
        key = key if isinstance(key, tuple) else (key,)
        label = ", ".join(f"{v} = {format_value(x)}" for v, x in zip(var, key))
        per_seed = {int(s): objs[pid] for pid, s in zip(g["point_id"], g["seed"])}
        out.append((label, claims.seed_table(per_seed)))
    return out


def claims_over_seeds(pc: pd.DataFrame, points: pd.DataFrame, var: list[str]) -> pd.DataFrame:
    """Per variant and claim: at how many seeds each verdict was reached."""
    from analysis import verdicts as V

    if not len(pc):
        return pd.DataFrame()
    df = pc.merge(points[["point_id"] + var], on="point_id", how="left")
    order = list(dict.fromkeys(pc["key"]))
    rows = []
    groups = df.groupby(var, sort=False, dropna=False) if var else [((), df)]
    for key, g in groups:
        key = key if isinstance(key, tuple) else (key,)
        for k in order:
            h = g[g["key"] == k]
            if not len(h):
                continue
            n = h["point_id"].nunique()
            rows.append({**{v: format_value(x) for v, x in zip(var, key)}, "claim": h["claim"].iloc[0],
                         "§": h["section"].iloc[0], "paper": h["paper"].iloc[0],
                         **{v: f"{int((h['verdict'] == v).sum())} of {n}" for v in V.VERDICTS}})
    return pd.DataFrame(rows)


# ------------------------------------------------------------------ the document
def build(out: Path):
    from psl_repro.report import Doc

    con = duckdb.connect(str(Path(out) / "sweep.duckdb"), read_only=True)
    try:
        meta = dict(con.execute("SELECT key, value FROM sweep_meta").fetchall())
        points = con.execute("SELECT * FROM sweep_points ORDER BY rowid").df()
        tables = {r[0] for r in con.execute("SELECT table_name FROM information_schema.tables").fetchall()}
        trials = (con.execute("SELECT * FROM point_trials").df() if "point_trials" in tables
                  else pd.DataFrame(columns=["point_id", "mode"]))
        stored = (dict(con.execute("SELECT point_id, claims_json FROM point_claims").fetchall())
                  if "point_claims" in tables else {})
        learners, longest = {}, []
        for pid, rel in points.loc[points["status"] == "finished", ["point_id", "log_path"]].itertuples(index=False):
            learners[pid] = _learner_of(Path(out) / rel)
            longest.append(_longest_demo_s(Path(out) / rel))
    finally:
        con.close()
    grid = json.loads(meta["grid_json"])
    keys = [k for k in GRID_KEYS if k in grid["grid"]]
    h = point_headlines(points, trials)
    figdir = Path(out) / "figures"
    figdir.mkdir(parents=True, exist_ok=True)
    d = Doc()
    d.h(1, f"psl_repro sweep: {Path(out).name}")
    d.p(f"Reproduction of {paper.CITATION}. {len(points)} points of profile **{grid['profile']}** "
        f"(trial step limit {grid['max_steps']}); grid: " +
        "; ".join(f"{k} = {', '.join(format_value(v) for v in grid['grid'][k])}" for k in keys) +
        ". Every number is computed from `sweep.duckdb` (table `point_trials`, one copy of each point's `trials` "
        f"rows); the paper's numbers come from `analysis/paper.py`. Bootstrap intervals: 95 %, percentile, "
        f"{metrics.N_RESAMPLES} resamples, seed {metrics.DEFAULT_SEED}.")
    if meta.get("description"):
        d.p(meta["description"])
    if (warn := step_limit_warning(grid["max_steps"], longest)):
        d.p(warn)
    used = sorted(set(learners.values()))
    d.p(f"Learner: **{', '.join(used) or 'none finished'}** (from each point's `runs.config_json`).")
    bad = points[points["status"] != "finished"]
    if len(bad):
        d.p(f"**{len(bad)} point(s) did not finish:**")
        d.ul(f"`{r.point_id}`: {r.status}{' — ' + r.error if isinstance(r.error, str) else ''}" for r in bad.itertuples())

    pc, objs = point_claims(out, points, stored)
    if len(pc):
        from analysis import claims as C, verdicts as V

        d.h(2, "Claims over seeds")
        d.p("Each point's claims table (the run report's, computed from the point's own `log.duckdb` by the rules of "
            "`analysis/verdicts.py`), judged again with the **seed as the unit**: the verdict at every seed, then per "
            "claim part the seed-level estimate with a 95 % cluster-bootstrap interval over seeds (seeds resampled "
            f"with replacement, {metrics.N_RESAMPLES} resamples, generators from `psl_repro/seeding.py`) judged by the "
            "same rule of its kind: " + "; ".join(f"{k}: {t}" for k, t in V.RULE_TEXT.items()) + ". A share's seed "
            f"level pools the seeds' runs (Σk / Σn, resampled by seed) against the paper's {V.PAPER_RUNS} runs drawn "
            "binomially; a direction or a null judges the mean of the seeds' effects (a null: Cohen's d). Derived and "
            "alternative rows are shown and not counted. With few seeds the percentile interval cannot reach past the "
            "seeds' own range, so it is narrow: read it beside the seed columns.")
        for label, tab in seed_level_tables(objs, points, [k for k in keys if k != "seed"]):
            if label:
                d.h(3, label)
            n = C.seed_tally(tab)
            seeds = [c for c in tab.columns if c.startswith("seed ")]
            d.p(f"Seed-level verdicts of the {sum(n.values())} counted claims over {len(seeds)} seeds: "
                + ", ".join(f"{n[v]} {v}" for v in V.VERDICTS) + ".")
            d.table(tab.drop(columns="key"))

    d.h(2, "Goal-reach rates per point")
    tab = pd.DataFrame({"point": h["point_id"], "status": h["status"], "trials": h["n"],
                        **{label: [_rate(r, col) for _, r in h.iterrows()] for col, label, _ in RATES},
                        "time p (path)": [_num("t-test", x) for x in h["time_p"]],
                        "time p (place)": [_num("t-test", x) for x in h["time_p_place"]],
                        "seconds": h["wall_seconds"].round(1)})
    d.table(tab)
    if (points["status"] == "finished").any():
        d.img(fig_point_rates(h, figdir / "sweep_point_rates.png"),
              "Goal-reach rates of every point with 95 % bootstrap intervals; dotted lines: the paper's rates.")

    var = [k for k in keys if k != "seed"]
    if "seed" in keys and len(grid["grid"]["seed"]) > 1:
        d.h(2, "Across seeds: mean and seed-to-seed spread, beside the paper")
        d.p("Per variant, each headline number over the seeds: mean, standard deviation (percentage points), "
            "smallest and largest, and whether the paper's value lies between them.")
        d.table(spread_table(across_seeds(h, keys), var))
    swept = [k for k in var if len(grid["grid"][k]) > 1]
    if swept:
        d.h(2, "Ablations")
        d.p("One table per swept parameter: each headline number's mean ± sd (percentage points) over the points "
            "holding the value (seeds, and any other swept values), the median time-test p, and the paper's.")
        for k in swept:
            d.h(3, k)
            d.p(VARIANT_NOTES.get(k, k))
            d.table(ablation_table(h, k))
            d.img(fig_parameter(h, k, figdir / f"sweep_{k}.png"),
                  f"Goal-reach rates against {k}: mean ± sd over the points of each value.")
    differ.section(d, points, trials, keys, grid, figdir)
    return d


def _rate(r, col: str) -> str:
    from analysis.results import pct_ci

    return pct_ci(r[col], r[f"{col}_lo"], r[f"{col}_hi"]) if f"{col}_lo" in r else "–"


def step_limit_warning(max_steps: int, longest_demo_s: list) -> str | None:
    """A warning when the step limit is shorter than a demonstration: such trials can hardly
    reach a goal, so every rate is a 'failed' by construction (issue 19)."""
    from psl_repro.world.kinematics import DT

    known = [s for s in longest_demo_s if s is not None]
    if not known or max_steps * DT >= max(known):
        return None
    return (f"**Warning:** the trial step limit ({max_steps} steps = {max_steps * DT:g} s) is below the "
            f"demonstrations' durations (the longest {max(known):.1f} s): most trials end at the limit before "
            f"they can reach a goal, so these rates say little about the paper's.")


def _longest_demo_s(log: Path) -> float | None:
    con = duckdb.connect(str(log), read_only=True)
    try:
        row = con.execute("SELECT max(duration_s) FROM demos").fetchone()
    except duckdb.Error:
        row = None
    finally:
        con.close()
    return None if row is None else row[0]


def _learner_of(log: Path) -> str:
    con = duckdb.connect(str(log), read_only=True)
    try:
        row = con.execute("SELECT config_json FROM runs ORDER BY started_at DESC LIMIT 1").fetchone()
    finally:
        con.close()
    return json.loads(row[0]).get("learner", "psl") if row else "?"


def write_sweep_report(out: Path) -> tuple[Path, Path]:
    out = Path(out)
    d = build(out)
    md, htm = out / "sweep.md", out / "sweep.html"
    from psl_repro.report import write_text

    write_text(md, d.markdown(out))
    write_text(htm, d.html(f"psl_repro sweep {out.name}"))
    return md, htm
