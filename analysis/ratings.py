"""Ratings of covert runs by eye, as the paper judged them (Section 7: "the sensory-motor
patterns of all 180 covert runs were plotted (as in Figure 5B) and the goal was visually
identified"), and their agreement with each other and with the automatic judgements
(docs/explore.md, "Rating").

The ratings live in a side file beside the log, ``<log>.ratings.jsonl`` (``log.duckdb`` ->
``log.ratings.jsonl``): one JSON object a line, appended by the rating page only, never in the
log, so the log's tables and digests stay as they were and a read-only log can be rated. An
answer changed later is a later line; the last line of a (rater, round, trial) counts.
"""

from __future__ import annotations

import json
import os
import re
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pandas as pd

from analysis import agreement, data, metrics, paper
from psl_repro.outcomes import Outcome

#: the two rating rounds: what the plot shows along the run's percepts
ROUNDS = {
    "path": "round 1: the path reconstructed from the covert actions (dead-reckoned), as in Figure 5B",
    "place": "round 2: the imagined-place track (where the demonstrations recorded each predicted percept)",
}
FAILED = Outcome.FAILED  # the answer for a run that reaches no goal
RATER_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,39}$")
COLUMNS = ("rater", "round", "trial_id", "answer", "rated_at", "position", "deck_seed", "run_id")
MAX_LINE = 4096


def ratings_path(db: Path) -> Path:
    """The side file of a log: ``runs/x/log.duckdb`` -> ``runs/x/log.ratings.jsonl``."""
    db = Path(db)
    return db.with_name(db.stem + ".ratings.jsonl")


def check_rater(name: str) -> str:
    if not RATER_NAME.match(name or ""):
        raise ValueError(f"rater name {name!r}: use 1-40 letters, digits, '_', '.' or '-', starting with a letter or digit")
    return name


def record(rater: str, round_: str, trial_id: int, answer: str, position: int, deck_seed: int, run_id: str | None,
           now: datetime | None = None) -> dict:
    return {"rater": rater, "round": round_, "trial_id": int(trial_id), "answer": answer,
            "rated_at": (now or datetime.now(timezone.utc)).isoformat(timespec="milliseconds"),
            "position": int(position), "deck_seed": int(deck_seed), "run_id": run_id}


def append(path: Path, rec: dict) -> None:
    """One record as one line, appended whole (O_APPEND, one write, fsync): concurrent raters'
    lines never interleave, and a crash loses at most the line being written."""
    line = (json.dumps(rec, separators=(",", ":"), sort_keys=True) + "\n").encode()
    if len(line) > MAX_LINE:
        raise ValueError("rating record too long")
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        os.write(fd, line)
        os.fsync(fd)
    finally:
        os.close(fd)


def read(path: Path) -> pd.DataFrame:
    """Every record of a side file (missing file: none); a torn or foreign line is skipped."""
    rows = []
    p = Path(path)
    if p.is_file():
        with open(p, encoding="utf-8", errors="replace") as f:
            for line in f:
                try:
                    r = json.loads(line)
                except ValueError:
                    continue
                if isinstance(r, dict) and {"rater", "round", "trial_id", "answer"} <= set(r):
                    rows.append({c: r.get(c) for c in COLUMNS})
    return pd.DataFrame(rows, columns=list(COLUMNS))


def latest(records: pd.DataFrame) -> pd.DataFrame:
    """The answer that counts per (rater, round, trial): the last one given."""
    if not len(records):
        return records
    return (records.drop_duplicates(["rater", "round", "trial_id"], keep="last")
            .sort_values(["rater", "round", "trial_id"]).reset_index(drop=True))


def outcome_of(answer, goal_area) -> Outcome:
    """An answer (a goal area or ``failed``) as an outcome of the run's goal."""
    if answer is None or answer == FAILED or (isinstance(answer, float) and np.isnan(answer)):
        return Outcome.FAILED
    return Outcome.CORRECT if answer == goal_area else Outcome.WRONG_GOAL


def deck(trials: pd.DataFrame) -> pd.DataFrame:
    """The runs to rate: the covert runs with a goal (λ mode goal), by trial id."""
    t = trials[(trials["mode"] == "covert") & trials["goal_area"].notna()]
    return t.sort_values("trial_id").reset_index(drop=True)


# ------------------------------------------------------------------ tables
def _answer(goal) -> str:
    return FAILED if goal is None or (isinstance(goal, float) and np.isnan(goal)) else str(goal)


def automatic(trials: pd.DataFrame, coherent: pd.Series | None) -> dict[str, pd.Series]:
    """Each automatic judgement of the covert runs as an answer per trial_id (the goal it finds, or
    ``failed``); the coherent reenactment as ``correct`` / ``not`` (it names no other goal)."""
    t = deck(trials).set_index("trial_id")
    out = {"path": t["reached_goal"].map(_answer), "place": t["place_goal"].map(_answer),
           "sensory": t["sensory_goal"].map(_answer)}
    if coherent is not None:
        out["coherent"] = coherent.reindex(t.index).fillna(False).map(lambda c: Outcome.CORRECT if c else "not")
    return out


def split_table(rated: pd.DataFrame, trials: pd.DataFrame, seed: int = metrics.DEFAULT_SEED) -> pd.DataFrame:
    """Per rater and round: runs rated of the deck, and the outcome split with 95 % bootstrap
    intervals, beside the paper's (Section 7: 75 / 7 / 18)."""
    d = deck(trials).set_index("trial_id")
    rows = []
    for (rater, rnd), g in rated.groupby(["rater", "round"], sort=True):
        g = g[g["trial_id"].isin(d.index)]
        oc = [outcome_of(a, d.at[t, "goal_area"]) for a, t in zip(g["answer"], g["trial_id"])]
        row = {"rater": rater, "round": rnd, "rated": f"{len(g)} of {len(d)}"}
        for o in metrics.OUTCOMES:
            name = o.label
            hit = np.array([x == o for x in oc], dtype=float)
            lo, hi = metrics.proportion_ci(hit, seed=seed)
            share = hit.mean() if len(hit) else float("nan")
            row[name] = "–" if not len(hit) else f"{100 * share:.0f} % ({100 * lo:.0f}–{100 * hi:.0f})" \
                if np.isfinite(lo) else f"{100 * share:.0f} %"
            row[f"paper {name}"] = f"{100 * paper.GOAL_RATES['covert'][o]:.0f} %"
        rows.append(row)
    cols = ["rater", "round", "rated"] + [c for o in metrics.OUTCOMES for c in (o.label, f"paper {o.label}")]
    return pd.DataFrame(rows, columns=cols)


def kappa_table(rated: pd.DataFrame, trials: pd.DataFrame, coherent: pd.Series | None = None,
                seed: int = metrics.DEFAULT_SEED) -> pd.DataFrame:
    """Cohen's κ with 95 % bootstrap intervals: every pair of raters in a round (on the runs both
    rated), and each rater against each automatic judgement. Answers are compared as given (a goal
    area or ``failed``); against the coherent reenactment, as correct or not."""
    d = deck(trials).set_index("trial_id")
    auto = automatic(trials, coherent)
    rows = []

    def add(rnd, a_name, b_name, a: pd.Series, b: pd.Series, scale: str):
        common = a.index.intersection(b.index)
        if not len(common):
            return
        k = agreement.cohen_kappa(a.loc[common].to_numpy(), b.loc[common].to_numpy(), seed=seed)
        rows.append({"round": rnd, "a": a_name, "b": b_name, "runs": k.n, "agree": f"{100 * k.observed:.0f} %",
                     "κ": k.kappa, "κ lo": k.lo, "κ hi": k.hi, "scale": scale})

    for rnd, g in rated.groupby("round", sort=True):
        g = g[g["trial_id"].isin(d.index)]
        per = {r: x.set_index("trial_id")["answer"] for r, x in g.groupby("rater", sort=True)}
        names = sorted(per)
        for i, a in enumerate(names):
            for b in names[i + 1:]:
                add(rnd, a, b, per[a], per[b], "goal or failed")
        for a in names:
            for j, s in auto.items():
                if j == "coherent":
                    ans = per[a]
                    corr = pd.Series([outcome_of(x, d.at[t, "goal_area"]) == Outcome.CORRECT for t, x in ans.items()],
                                     index=ans.index).map(lambda c: Outcome.CORRECT if c else "not")
                    add(rnd, a, "coherent reenactment", corr, s, "correct or not")
                else:
                    add(rnd, a, f"{j} judgement", per[a], s, "goal or failed")
    return pd.DataFrame(rows, columns=["round", "a", "b", "runs", "agree", "κ", "κ lo", "κ hi", "scale"])


def coherent_from_log(con, trials: pd.DataFrame) -> pd.Series:
    ids = deck(trials)["trial_id"].tolist()
    if not ids:
        return pd.Series(dtype=bool)
    places = con.execute("SELECT trial_id, step, place_x, place_y FROM trial_events WHERE trial_id IN ("
                         + ", ".join(str(int(i)) for i in ids) + ")").df()
    return agreement.coherent_correct(trials, places, dt=data.step_seconds(con))


def summary(con, db: Path, ratings: Path | None = None, seed: int = metrics.DEFAULT_SEED) -> dict | None:
    """The split and κ tables of a log's ratings, or None when nobody has rated it."""
    recs = read(ratings or ratings_path(db))
    if not len(recs):
        return None
    # answers given on another run's log (a side file copied beside the wrong log) are set aside
    run = con.execute("SELECT run_id FROM runs ORDER BY started_at DESC LIMIT 1").fetchall()
    foreign = recs["run_id"].notna() & (recs["run_id"] != (run[0][0] if run else None))
    recs = recs[~foreign]
    if not len(recs):
        return None
    trials = data.trials(con)
    rated = latest(recs)
    coh = coherent_from_log(con, trials)
    return {"file": str(ratings or ratings_path(db)), "records": len(recs), "foreign": int(foreign.sum()),
            "raters": sorted(rated["rater"].unique()),
            "split": split_table(rated, trials, seed), "kappa": kappa_table(rated, trials, coh, seed),
            "coherent": int(coh.sum()), "deck": len(deck(trials))}


def kappa_text(df: pd.DataFrame) -> pd.DataFrame:
    """The κ table with its interval in one column, for printing."""
    out = df.drop(columns=["κ", "κ lo", "κ hi"]).copy()
    out.insert(4, "κ (95 % interval)", [("–" if not np.isfinite(k) else f"{k:.2f}") +
                                        ("" if not np.isfinite(lo) else f" ({lo:.2f} to {hi:.2f})")
                                        for k, lo, hi in zip(df["κ"], df["κ lo"], df["κ hi"])])
    return out


def describe() -> list[str]:
    """How the tables are computed, one line each (analyze and the report)."""
    return [
        "each rater judged the covert runs one at a time, in an order drawn from their name, plotted as in Figure 5B "
        "without condition, goal, judgement or trial id; " f"the answer is a goal area or '{FAILED}'",
        f"outcome: the answer against the run's goal (correct / other goal / failed); paper: {paper.rate_text('covert')}",
        "Cohen's κ = (p_o - p_e) / (1 - p_e) on the runs both sides judged; 95 % percentile bootstrap over runs "
        f"({metrics.N_RESAMPLES} resamples, seed {metrics.DEFAULT_SEED})",
        "automatic judgements: the goal first reached by the dead-reckoned path, by the imagined place and by the sensory "
        f"classifier (or '{FAILED}'); the coherent reenactment: correct by the imagined place with no imagined-place move over "
        f"{agreement.COHERENT_JUMP_M:g} m before its goal time, compared as correct or not",
    ]


def print_tables(s: dict, say=print) -> None:
    say(f"\nratings by eye ({s['file']}: {len(s['raters'])} rater(s), {s['records']} answers given; "
        f"{s['deck']} covert runs to rate; {s['coherent']} coherent reenactments"
        + (f"; {s['foreign']} answers given on another run's log set aside" if s["foreign"] else "") + "):")
    for line in describe():
        say("  " + line)
    say(s["split"].to_string(index=False))
    if len(s["kappa"]):
        say("\nagreement (Cohen's κ):")
        say(kappa_text(s["kappa"]).to_string(index=False))


def csv_rows(con, db: Path, ratings: Path | None = None) -> pd.DataFrame:
    """Every answer given (not only the last), with the run's condition and goal and the answer's
    outcome: the export for the organiser (``ratings --db LOG``)."""
    recs = read(ratings or ratings_path(db))
    t = data.trials(con).set_index("trial_id")
    out = recs.copy()
    out["condition"] = [t.at[i, "condition"] if i in t.index else None for i in out["trial_id"]]
    out["goal_area"] = [t.at[i, "goal_area"] if i in t.index else None for i in out["trial_id"]]
    out["outcome"] = [outcome_of(a, g) for a, g in zip(out["answer"], out["goal_area"])]
    out["counts"] = ~out.duplicated(["rater", "round", "trial_id"], keep="last")
    return out
