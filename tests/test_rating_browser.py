"""The rating page and the explorer's working parts in a real browser (issue 34): a scripted
rater rates 10 runs, reloads, resumes, changes an answer and the κ table appears in the
explorer; the condition overview, search by id, export, the rerun command and two logs.

Skips with one line without Selenium, Chromium or chromedriver (tests/test_explore_browser.py).
Screenshots go under pytest's tmp dir, or ``$PSL_REPRO_EXPLORE_SHOTS``."""

from __future__ import annotations

import base64
import os
import shutil
from pathlib import Path

import pytest

from psl_repro.explore import browser
from tests.explore_helpers import explore_log, start_explore, stop  # noqa: F401  (explore_log: a fixture)

MISSING = browser.missing()
pytestmark = pytest.mark.skipif(MISSING is not None, reason=MISSING or "")


@pytest.fixture(scope="module")
def deck_log(explore_log, tmp_path_factory) -> Path:
    """A copy of the session's log whose covert runs are there twice (new trial ids, the same
    rows): enough runs to rate 10 of a quick-profile log's nine. A test fixture only."""
    import duckdb

    db = tmp_path_factory.mktemp("deck") / "log.duckdb"
    shutil.copy(explore_log, db)
    con = duckdb.connect(str(db))
    try:
        top = con.execute("SELECT max(trial_id) + 1 FROM trials").fetchall()[0][0]
        ids = "(SELECT trial_id FROM trials WHERE mode = 'covert')"
        con.execute(f"INSERT INTO trial_events SELECT * REPLACE (trial_id + {top} AS trial_id) FROM trial_events "
                    f"WHERE trial_id IN {ids}")
        con.execute(f"INSERT INTO context_signals SELECT * REPLACE (trial_id + {top} AS trial_id) FROM context_signals "
                    f"WHERE trial_id IN {ids}")
        con.execute(f"INSERT INTO trials SELECT * REPLACE (trial_id + {top} AS trial_id, repetition + 1 AS repetition) "
                    "FROM trials WHERE mode = 'covert'")
    finally:
        con.close()
    return db


def _shots(tmp_path) -> Path:
    p = Path(os.environ.get("PSL_REPRO_EXPLORE_SHOTS") or tmp_path)
    p.mkdir(parents=True, exist_ok=True)
    return p


def _errors(driver) -> list[dict]:
    return [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]


def _ready(driver, url: str) -> None:
    driver.get(url)
    browser.wait_for(driver, "document.body.dataset.state === 'ready'")


@pytest.mark.slow
def test_a_scripted_rater_rates_reloads_resumes_and_the_kappa_table_appears(deck_log, tmp_path):
    import duckdb

    side = tmp_path / "ratings.jsonl"
    con = duckdb.connect(str(deck_log), read_only=True)
    try:
        conditions = [r[0] for r in con.execute("SELECT DISTINCT condition FROM trials").fetchall()]
        n_covert = con.execute("SELECT count(*) FROM trials WHERE mode = 'covert'").fetchall()[0][0]
    finally:
        con.close()
    assert n_covert >= 10
    proc, url = start_explore(deck_log, "--rate", "alice", "--ratings", str(side))
    driver = browser.make_driver(1400, 900)
    try:
        _ready(driver, url + "/")
        browser.wait_for(driver, "document.body.dataset.shown === 'path:0'")
        assert driver.find_element("id", "progress").text == f"run 1 of {n_covert} · 0 of {n_covert} rated in this round"
        choices = [b.get_attribute("data-value") for b in driver.find_elements("css selector", "#choices button")]
        assert choices == ["kitchen", "tv", "elevator", "failed"]
        for k in range(10):  # a scripted rater: one answer per run, the page moves on by itself
            driver.find_element("id", f"choice-{choices[k % 4]}").click()
            browser.wait_for(driver, f"document.body.dataset.answered === '{k + 1}' && "
                                     f"document.body.dataset.shown === 'path:{k + 1}'")
            # blinded: nothing on the page or in its state names a condition, goal, judgement or trial id
            text = driver.execute_script("return document.body.innerText + ' ' + JSON.stringify(window.__rate.state) + "
                                         "' ' + JSON.stringify(Object.assign({}, window.__rate.item, "
                                         "{pose: 0, imagined: 0, laser: 0}))").lower()
            for word in ["trial", "condition", "outcome", "correct", "wrong", "context", *conditions]:
                assert word not in text, word
        shots = _shots(tmp_path)
        assert driver.save_screenshot(str(shots / "rate_round1.png"))
        driver.refresh()  # reload: the page resumes where it stopped, from the side file
        browser.wait_for(driver, "document.body.dataset.state === 'ready' && document.body.dataset.shown === 'path:10'")
        assert driver.find_element("id", "progress").text.startswith(f"run 11 of {n_covert} · 10 of {n_covert} rated")
        _ready(driver, url + "/?again")  # a fresh visit (no position in the URL) resumes at the first unrated run
        browser.wait_for(driver, "document.body.dataset.shown === 'path:10'")
        driver.find_element("id", "prev").click()  # go back and change an answer
        browser.wait_for(driver, "document.body.dataset.shown === 'path:9'")
        assert "chosen" in driver.find_element("id", f"choice-{choices[9 % 4]}").get_attribute("class")
        driver.find_element("id", "choice-failed").click()
        browser.wait_for(driver, "window.__rate.state.answers[9] === 'failed' && document.body.dataset.answered === '10'")
        driver.find_element("id", "round-place").click()  # the second, labelled round: its own order and answers
        browser.wait_for(driver, "document.body.dataset.shown === 'place:0' && document.body.dataset.answered === '0'")
        assert driver.find_element("id", "round-label").text.startswith("round 2: the imagined-place track")
        driver.find_element("id", "choice-tv").click()
        browser.wait_for(driver, "document.body.dataset.answered === '1'")
        assert driver.save_screenshot(str(shots / "rate_round2.png"))
        assert float(driver.execute_script("return document.body.dataset.loadMs")) > 0
        assert _errors(driver) == []
    finally:
        driver.quit()
        stop(proc)
    from analysis import ratings as AR

    got = AR.latest(AR.read(side))
    assert len(got[got["round"] == "path"]) == 10 and len(got[got["round"] == "place"]) == 1
    # the organiser's view: the explorer (not blinded) shows the split and the κ table
    proc, url = start_explore(deck_log, "--ratings", str(side))
    driver = browser.make_driver(1400, 900)
    try:
        _ready(driver, url + "/")
        driver.find_element("id", "tab-ratings").click()
        browser.wait_for(driver, "document.body.dataset.ratings === 'shown'")
        rows = driver.find_elements("css selector", "#kappa-table tbody tr")
        cells = [[td.text for td in r.find_elements("tag name", "td")] for r in rows]
        assert {c[2] for c in cells if c[0] == "path"} == {"path judgement", "place judgement", "sensory judgement",
                                                          "coherent reenactment"}
        assert all(c[1] == "alice" and c[3] == "10" for c in cells if c[0] == "path")
        assert _errors(driver) == []
        assert driver.save_screenshot(str(_shots(tmp_path) / "explore_ratings.png"))
    finally:
        driver.quit()
        stop(proc)


def test_overview_search_export_rerun_and_two_logs(deck_log, explore_log, tmp_path):
    proc, url = start_explore(explore_log, "--db", str(deck_log))
    driver = browser.make_driver(1400, 900)
    try:
        _ready(driver, url + "/")
        # the list fits 1400 px without scrolling sideways
        assert driver.execute_script("const w = document.getElementById('list-wrap'); return w.scrollWidth <= w.clientWidth")
        trials = driver.execute_script("return window.__explore.trials")
        cond = next(t["condition"] for t in trials if t["mode"] == "covert")
        driver.execute_script(f"const s = document.getElementById('f-condition'); s.value = '{cond}'; "
                              "s.dispatchEvent(new Event('change'));")
        driver.find_element("id", "overview").click()
        browser.wait_for(driver, f"document.body.dataset.overview === '0:{cond}'")
        assert f"{cond} (log A): 2 runs" in driver.find_element("id", "overview-title").text
        # a click on a drawn track opens its run
        hit = driver.execute_script("const O = window.__explore.overview; const h = O.hits[Math.floor(O.hits.length / 2)]; "
                                    "const r = document.getElementById('overview-map').getBoundingClientRect(); "
                                    "document.getElementById('overview-map').dispatchEvent(new MouseEvent('click', "
                                    "{clientX: r.left + h[0], clientY: r.top + h[1], bubbles: true})); return O.runs[h[2]].trial_id")
        runs = driver.execute_script("return window.__explore.overview.runs.map((r) => r.trial_id)")
        assert hit in runs
        # the nearest drawn point decides (tracks may overlap): one of the condition's runs opens
        browser.wait_for(driver, "(document.body.dataset.opened || '').startsWith('trial:')")
        assert int(driver.execute_script("return document.body.dataset.opened").split(":")[1]) in runs
        # search by trial id
        tid = next(t["trial_id"] for t in trials if t["mode"] == "overt")
        box = driver.find_element("id", "f-id")
        driver.execute_script("document.body.dataset.opened = ''")  # it may be open already (the overview's click)
        box.clear()
        box.send_keys(str(tid), "\n")
        browser.wait_for(driver, f"document.body.dataset.opened === 'trial:{tid}'")
        row = next(t for t in trials if t["trial_id"] == tid)
        seed, rerun = driver.execute_script("return [document.getElementById('seed-0').textContent, "
                                            "document.getElementById('rerun-0').textContent]")
        assert seed == str(row["seed"])  # exact: 63-bit seeds travel as text
        assert rerun == f"python -m psl_repro trial --db {explore_log} --trial-id {tid}"
        # the steps as CSV and the view as PNG
        csv = driver.execute_async_script("const done = arguments[arguments.length - 1]; "
                                          "fetch(document.getElementById('csv-0').href).then((r) => r.text()).then(done);")
        lines = csv.strip().splitlines()
        assert lines[0].startswith("trial_id,step,") and len(lines) == 1 + row["n_steps"]
        png = driver.execute_script("return window.__exportPng()")
        assert png.startswith("data:image/png;base64,")
        assert base64.b64decode(png.split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"
        # compare with the second log: the same condition, mode and repetition there; panels in view
        assert driver.find_element("id", "compare-log").get_attribute("value") == "1"
        driver.find_element("id", "compare-toggle").click()
        browser.wait_for(driver, "window.__explore.views[1] && window.__explore.views[1].log === 1")
        other = driver.execute_script("return window.__explore.views[1].d.row")
        assert (other["condition"], other["mode"], other["repetition"]) == (row["condition"], row["mode"], row["repetition"])
        assert "&blog=1" in driver.current_url
        for col in (0, 1):
            bottom = driver.execute_script(f"return document.querySelector('#col-{col} canvas.panel[data-panel=commands]')"
                                           ".getBoundingClientRect().bottom")
            assert bottom <= driver.execute_script("return window.innerHeight"), (col, bottom)
        labels = driver.execute_script("return [...document.querySelectorAll('#col-0 .legend')].map((e) => e.textContent)")
        assert any("u_lin in m/s" in t for t in labels) and any("eq. 14" in t for t in labels)
        assert driver.save_screenshot(str(_shots(tmp_path) / "explore_two_logs.png"))
        assert _errors(driver) == []
    finally:
        driver.quit()
        stop(proc)
