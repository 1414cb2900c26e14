"""Ratings by eye (issue 34): Cohen's κ against hand computations, the coherent reenactment, the
side file, the blinded rating server (no leak of condition, goal, judgement or trial id; the log
unchanged), ``analyze`` and the CSV export, and ``trial --trial-id``."""

from __future__ import annotations

import json
import shutil
import urllib.error
import urllib.request

import numpy as np
import pandas as pd
import pytest

from analysis import agreement
from analysis import ratings as AR
from tests.conftest import cli, run_cli
from tests.explore_helpers import explore_log, start_explore, stop  # noqa: F401  (explore_log: a fixture)


# ---------------------------------------------------------------- κ by hand
def test_kappa_matches_a_hand_computation():
    # 50 items: both yes 20, a yes / b no 5, a no / b yes 10, both no 15
    a = ["y"] * 20 + ["y"] * 5 + ["n"] * 10 + ["n"] * 15
    b = ["y"] * 20 + ["n"] * 5 + ["y"] * 10 + ["n"] * 15
    k = agreement.cohen_kappa(a, b)
    # p_o = 35/50 = 0.7; p_e = 0.5 * 0.6 + 0.5 * 0.4 = 0.5; κ = 0.2 / 0.5 = 0.4
    assert (k.n, k.observed, k.expected) == (50, pytest.approx(0.7), pytest.approx(0.5))
    assert k.kappa == pytest.approx(0.4)
    assert k.lo < 0.4 < k.hi and k.hi - k.lo < 0.6
    assert agreement.cohen_kappa(a, b) == k  # seeded: the same interval again
    assert agreement.cohen_kappa(b, a).kappa == pytest.approx(0.4)  # symmetric


def test_kappa_three_labels_by_hand():
    # rater a: k k t e f ; rater b: k t t e e   -> agree on 3 of 5
    a, b = ["kitchen", "kitchen", "tv", "elevator", "failed"], ["kitchen", "tv", "tv", "elevator", "elevator"]
    k = agreement.cohen_kappa(a, b, seed=None)
    # margins a: k 2, t 1, e 1, f 1; b: k 1, t 2, e 2, f 0 -> p_e = (2*1 + 1*2 + 1*2 + 0) / 25 = 6/25
    assert k.observed == pytest.approx(3 / 5) and k.expected == pytest.approx(6 / 25)
    assert k.kappa == pytest.approx((3 / 5 - 6 / 25) / (1 - 6 / 25))
    assert np.isnan(k.lo) and np.isnan(k.hi)


def test_kappa_edges():
    assert agreement.cohen_kappa(list("abca"), list("abca")).kappa == pytest.approx(1.0)
    assert np.isnan(agreement.cohen_kappa(["x"] * 5, ["x"] * 5).kappa)  # no variation: undefined
    assert agreement.cohen_kappa(list("abab"), list("baba")).kappa == pytest.approx(-1.0)
    assert agreement.cohen_kappa([], []).n == 0
    with pytest.raises(ValueError):
        agreement.cohen_kappa([1, 2], [1])


def test_coherent_reenactment_by_hand():
    trials = pd.DataFrame({"trial_id": [1, 2, 3, 4], "mode": ["covert"] * 3 + ["overt"],
                           "place_outcome": ["correct", "correct", "failed", "correct"],
                           "place_time_s": [1.0, 1.0, np.nan, 1.0]})
    rows = []
    for tid, xs in ((1, [0, 0.5, 1.0, 1.5, 5.0]),  # the 3.5 m jump comes at step 5 (0.25 s) < 1.0 s
                    (2, [0, 0.5, 1.0, 1.5, 2.0]),  # no jump over 2 m
                    (3, [0, 0, 0, 0, 0])):
        rows += [{"trial_id": tid, "step": s, "place_x": x, "place_y": 0.0} for s, x in enumerate(xs)]
    got = agreement.coherent_correct(trials, pd.DataFrame(rows))
    assert got.to_dict() == {1: False, 2: True, 3: False}
    # a jump after the goal time does not count; a missing place is skipped, not a jump
    late = pd.DataFrame([{"trial_id": 1, "step": s, "place_x": x, "place_y": 0.0}
                         for s, x in enumerate([0, np.nan, 0.5] + [0.5] * 30 + [9.0])])
    assert agreement.coherent_correct(trials.iloc[:1], late).to_dict() == {1: True}


# ---------------------------------------------------------------- side file and tables
def _trials():
    return pd.DataFrame({
        "trial_id": [10, 11, 12, 13], "mode": ["covert"] * 4, "condition": ["bed-kitchen", "bed-tv", "bed-tv", "x-y"],
        "goal_area": ["kitchen", "tv", "tv", "elevator"], "reached_goal": [None, "tv", None, None],
        "place_goal": ["kitchen", "tv", "kitchen", None], "sensory_goal": ["kitchen", "tv", "kitchen", "tv"]})


def test_side_file_keeps_the_last_answer(tmp_path):
    f = tmp_path / "log.ratings.jsonl"
    assert AR.ratings_path(tmp_path / "log.duckdb") == f
    for tid, ans in ((10, "kitchen"), (11, "failed"), (10, "tv")):
        AR.append(f, AR.record("ann", "path", tid, ans, 0, 0, "run"))
    with open(f, "a") as h:
        h.write('{"torn": tr\n')  # a torn line is skipped
    recs = AR.read(f)
    assert len(recs) == 3
    last = AR.latest(recs)
    assert dict(zip(last["trial_id"], last["answer"])) == {10: "tv", 11: "failed"}
    with pytest.raises(ValueError):
        AR.check_rater("../etc")


def test_split_and_kappa_tables_by_hand():
    tr = _trials()
    rated = pd.DataFrame({"rater": ["ann"] * 4 + ["bob"] * 4, "round": ["path"] * 8,
                          "trial_id": [10, 11, 12, 13] * 2,
                          "answer": ["kitchen", "tv", "failed", "failed", "kitchen", "tv", "kitchen", "failed"]})
    split = AR.split_table(rated, tr).set_index("rater")
    assert split.at["ann", "rated"] == "4 of 4" and split.at["ann", "correct"].startswith("50 %")
    assert split.at["bob", "other goal"].startswith("25 %") and split.at["ann", "paper correct"] == "75 %"
    coh = pd.Series([True, True, False, False], index=[10, 11, 12, 13])
    kt = AR.kappa_table(rated, tr, coh).set_index(["a", "b"])
    # ann vs bob agree on 3 of 4: a k t f f, b k t k f -> p_e = (1*2 + 1*1 + 2*1) / 16 = 5/16
    want = (3 / 4 - 5 / 16) / (1 - 5 / 16)
    assert kt.at[("ann", "bob"), "κ"] == pytest.approx(want) and kt.at[("ann", "bob"), "runs"] == 4
    # bob equals the place judgement (kitchen, tv, kitchen, failed) on every run
    assert kt.at[("bob", "place judgement"), "κ"] == pytest.approx(1.0)
    # ann's correct-or-not (c c n n) equals the coherent judgement's
    assert kt.at[("ann", "coherent reenactment"), "κ"] == pytest.approx(1.0)


# ---------------------------------------------------------------- the rating server
def _req(url, body=None, headers=None, method=None):
    req = urllib.request.Request(url, data=None if body is None else body.encode(), method=method,
                                 headers={"Content-Type": "application/json", **(headers or {})} if body is not None
                                 else (headers or {}))
    try:
        with urllib.request.urlopen(req, timeout=60) as r:
            return r.status, r.read().decode()
    except urllib.error.HTTPError as exc:
        return exc.code, exc.read().decode()


def _digest(db):
    return cli("digest", "--db", db).stdout


@pytest.fixture(scope="module")
def rated(explore_log, tmp_path_factory):
    """A rating server on the session's log with its side file in a tmp folder."""
    side = tmp_path_factory.mktemp("ratings") / "r.jsonl"
    before = _digest(explore_log)
    proc, url = start_explore(explore_log, "--rate", "ann", "--ratings", str(side))
    yield url, side, before
    if proc.poll() is None:
        stop(proc)


def test_rating_pages_name_no_condition_goal_judgement_or_id(rated, explore_log):
    import duckdb

    url, side, _ = rated
    status, text = _req(url + "/api/rate/path/state")
    st = json.loads(text)
    assert status == 200 and st["answered"] == 0 and st["next"] == 0
    assert [c["value"] for c in st["choices"]] == ["kitchen", "tv", "elevator", "failed"]
    con = duckdb.connect(str(explore_log), read_only=True)
    try:
        rows = con.execute("SELECT trial_id, condition, seed FROM trials WHERE mode = 'covert' ORDER BY trial_id").fetchall()
    finally:
        con.close()
    assert st["n"] == len(rows)
    for k in range(st["n"]):
        status, text = _req(url + f"/api/rate/path/{k}")
        item = json.loads(text)
        assert status == 200 and set(item) == {"k", "n", "round", "steps", "every", "pose", "imagined", "laser", "answer"}
        from psl_repro.explore.data import unpack

        assert len(unpack(item["pose"])) == len(unpack(item["imagined"])) == 3 * item["steps"]  # numbers only
        plain = json.dumps({key: v for key, v in item.items() if key not in ("pose", "imagined", "laser")}).lower()
        for word in ("trial", "condition", "goal", "outcome", "context", "seed", "correct", "wrong", "reached"):
            assert word not in plain, (word, k)
        for tid, cond, seed in rows:
            assert cond not in text and str(seed) not in plain and f'"{tid}"' not in plain
    # everything else of the log is refused while rating, and / is the rating page
    for path in ("/api/trials", "/api/trial/1", "/api/demos", "/api/overview/bed-kitchen", "/api/ratings"):
        assert _req(url + path)[0] == 404
    assert "psl_repro rating" in _req(url + "/")[1]


def test_answers_go_to_the_side_file_and_the_log_is_unchanged(rated, explore_log):
    from psl_repro.seeding import rating_order

    url, side, before = rated
    n = json.loads(_req(url + "/api/rate/path/state")[1])["n"]
    assert _req(url + "/api/rate/path/2", '{"answer": "tv"}')[0] == 200
    status, text = _req(url + "/api/rate/path/2", '{"answer": "failed"}')  # changed: the last counts
    st = json.loads(text)
    assert status == 200 and st["answers"][2] == "failed" and st["answered"] == 1
    # refused: an unknown answer, a form post, another origin, a position outside the deck
    assert _req(url + "/api/rate/path/3", '{"answer": "garden"}')[0] == 400
    assert _req(url + "/api/rate/path/3", "answer=tv", {"Content-Type": "application/x-www-form-urlencoded"})[0] == 415
    assert _req(url + "/api/rate/path/3", '{"answer": "tv"}', {"Origin": "http://evil.example"})[0] == 403
    port = url.rsplit(":", 1)[1]
    assert _req(url + "/api/rate/path/3", '{"answer": "tv"}', {"Host": f"evil.example:{port}",
                                                              "Origin": f"http://evil.example:{port}"})[0] == 403
    assert _req(url + f"/api/rate/path/{n}", '{"answer": "tv"}')[0] == 404
    recs = AR.read(side)
    assert list(recs["answer"]) == ["tv", "failed"] and set(recs["rater"]) == {"ann"}
    import duckdb

    con = duckdb.connect(str(explore_log), read_only=True)
    try:
        ids = [r[0] for r in con.execute("SELECT trial_id FROM trials WHERE mode = 'covert' ORDER BY trial_id").fetchall()]
    finally:
        con.close()
    assert set(recs["trial_id"]) == {ids[rating_order(0, "ann", 0, n)[2]]}  # the rater's own order
    assert _digest(explore_log) == before  # trials, trial_events, context_signals untouched


def test_a_returning_rater_resumes(explore_log, tmp_path):
    from psl_repro.explore.rating import Deck
    from psl_repro.explore.server import open_log

    side = tmp_path / "r.jsonl"
    con = open_log(explore_log)
    try:
        first = Deck(con, "bo", 0, side)
        for k, ans in ((0, "tv"), (1, "failed")):
            first.rate("path", k, ans)
        again = Deck(con, "bo", 0, side)  # a new server on the same side file
        st = again.state("path")
        assert st["answers"][:2] == ["tv", "failed"] and st["next"] == 2
        assert again.order == first.order and again.state("place")["answered"] == 0  # round 2 is its own
        assert Deck(con, "bo", 1, side).order != first.order  # another deck seed, another order
    finally:
        con.close()


def test_rate_bad_input(explore_log, tmp_path):
    def one_line(proc, needle):
        assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1 and needle in proc.stderr, proc.stderr

    one_line(cli("explore", "--db", explore_log, "--rate", "a/b", check=False), "--rate")
    one_line(cli("explore", "--db", explore_log, "--rate", "ann", "--ratings", tmp_path / "no" / "such" / "r.jsonl",
                 check=False), "--ratings")
    one_line(cli("explore", "--db", explore_log, "--db", explore_log, "--rate", "ann", check=False), "one --db")


# ---------------------------------------------------------------- analyze, the export
@pytest.fixture(scope="module")
def rated_copy(explore_log, tmp_path_factory):
    """A copy of the log with two raters' hand-made answers beside it."""
    import duckdb

    d = tmp_path_factory.mktemp("rated") / "log.duckdb"
    shutil.copy(explore_log, d)
    con = duckdb.connect(str(d), read_only=True)
    try:
        rows = con.execute("SELECT trial_id, goal_area, place_goal FROM trials WHERE mode = 'covert' "
                           "ORDER BY trial_id").fetchall()
    finally:
        con.close()
    side = AR.ratings_path(d)
    for i, (tid, goal, place) in enumerate(rows):
        AR.append(side, AR.record("ann", "path", tid, goal, i, 0, None))
        AR.append(side, AR.record("bob", "path", tid, place or "failed" if i % 3 else "failed", i, 0, None))
    return d, rows


def test_analyze_shows_the_ratings(rated_copy):
    d, rows = rated_copy
    out = cli("analyze", "--db", d).stdout
    assert "ratings by eye" in out and "agreement (Cohen's κ)" in out
    assert f"{len(rows)} of {len(rows)}" in out and "100 % " in out  # ann answered every goal: all correct
    assert "ann" in out and "bob" in out and "coherent reenactment" in out and "place judgement" in out


def test_ratings_csv_export(rated_copy, tmp_path):
    d, rows = rated_copy
    got = cli("ratings", "--db", d).stdout
    df = pd.read_csv(pd.io.common.StringIO(got))
    assert len(df) == 2 * len(rows) and {"rater", "round", "trial_id", "answer", "rated_at", "condition", "goal_area",
                                         "outcome", "counts"} <= set(df.columns)
    assert (df[df["rater"] == "ann"]["outcome"] == "correct").all()
    out = tmp_path / "r"
    assert "answers to" in cli("ratings", "--db", d, "--out", out).stdout and (out / "ratings.csv").read_text() == got
    assert "DIR/ratings.csv" in cli("ratings", "--db", d, "--out", tmp_path / "r.csv", check=False).stderr
    bad = cli("ratings", "--db", d, "--ratings", tmp_path / "none.jsonl", check=False)
    assert bad.returncode == 2 and "no such file" in bad.stderr


# ---------------------------------------------------------------- trial --trial-id
def test_trial_by_id_reruns_the_logged_trial(explore_log):
    import duckdb

    con = duckdb.connect(str(explore_log), read_only=True)
    try:
        tid, cond, mode, seed, outcome, n = con.execute(
            "SELECT trial_id, condition, mode, seed, outcome, n_steps FROM trials WHERE mode = 'covert' "
            "ORDER BY n_steps LIMIT 1").fetchall()[0]
    finally:
        con.close()
    line = cli("trial", "--db", explore_log, "--trial-id", tid).stdout
    assert line.startswith(f"{cond} {mode} seed {seed}: {outcome} ") and f"{n} steps" in line
    for args, needle in (((), "one of the arguments --trial-id --seed is required"),
                         (("--trial-id", "999999"), "--trial-id 999999: no such trial"),
                         (("--trial-id", str(tid), "--seed", "3"), "not allowed with"),
                         (("--seed", "3", "--mode", "covert"), "needs --condition")):
        p = cli("trial", "--db", explore_log, *args, check=False)
        assert p.returncode == 2 and needle in p.stderr and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert "(default 0)" not in cli("trial", "--help").stdout.split("--seed SEED", 2)[-1].split("--condition")[0]


def test_the_report_section_shows_the_ratings(rated_copy):
    from types import SimpleNamespace

    import duckdb

    from psl_repro.report import Doc, ReportInputs
    from psl_repro.report.inputs import rated
    from psl_repro.report.sections import section_ratings

    d, rows = rated_copy
    con = duckdb.connect(str(d), read_only=True)
    try:
        doc = Doc()
        section_ratings(doc, ReportInputs(ratings=rated(con, SimpleNamespace(has_trials=True, seed=0))))
    finally:
        con.close()
    md = doc.markdown(d.parent)
    assert "## Covert runs rated by eye" in md and f"| ann | path | {len(rows)} of {len(rows)} |" in md
    assert "| path | ann | bob |" in md and "coherent reenactment" in md
    empty = Doc()
    con = duckdb.connect(str(d), read_only=True)
    try:
        section_ratings(empty, ReportInputs(ratings=rated(con, SimpleNamespace(has_trials=False, seed=0))))
    finally:
        con.close()
    assert empty.blocks == []  # nothing without trials (or without ratings)


def test_rating_order_is_pinned():
    # a rater's order depends on the deck seed, the name and the round only (seeding.rating_order);
    # pinned so that a rater who resumes after an upgrade still sees the runs in the same order
    from psl_repro.seeding import rating_order

    assert rating_order(0, "alice", 0, 10).tolist() == [6, 9, 5, 8, 7, 4, 1, 2, 0, 3]
    assert sorted(rating_order(5, "bob", 1, 180).tolist()) == list(range(180))


def test_answers_from_another_runs_log_are_set_aside(rated_copy, tmp_path):
    import duckdb

    d, rows = rated_copy
    side = tmp_path / "mixed.jsonl"
    side.write_bytes(AR.ratings_path(d).read_bytes())
    AR.append(side, AR.record("cy", "path", rows[0][0], "tv", 0, 0, "another-run"))
    con = duckdb.connect(str(d), read_only=True)
    try:
        s = AR.summary(con, d, side)
    finally:
        con.close()
    assert s["foreign"] == 1 and s["raters"] == ["ann", "bob"]


def test_the_coherent_judgement_is_one_rule(explore_log):
    """The claims table (SQL over the log) and the rating tables (agreement.coherent_correct)
    judge every covert run alike, with the one jump length of analysis/distortions.py (on the
    paper logs of seeds 0 and 1: 67 and 42 coherent runs by both, no run judged apart)."""
    import duckdb

    from analysis import agreement, claims, distortions, reenactment

    assert agreement.COHERENT_JUMP_M == claims.COHERENT_JUMP_M == reenactment.COHERENT_JUMP_M == \
        distortions.COHERENT_JUMP_M
    con = duckdb.connect(str(explore_log), read_only=True)
    try:
        trials = con.execute("SELECT * FROM trials").df()
        jumps = claims.log_facts(con)["jumps"]
        places = con.execute("SELECT trial_id, step, place_x, place_y FROM trial_events").df()
    finally:
        con.close()
    by_claims = claims.coherent(trials, jumps).astype(bool)
    by_agreement = agreement.coherent_correct(trials, places).reindex(by_claims.index)
    assert len(by_claims) and by_claims.tolist() == by_agreement.tolist()
