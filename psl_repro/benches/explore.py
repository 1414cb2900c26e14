"""``bench explore``: the explorer's time from a click on a trial to the trial drawn (issue 22).

On the paper profile's log (``runs/paper-seed0/log.duckdb``, or ``$PSL_REPRO_BENCH_LOG``), the
longest trials (1000 steps, the step limit) are opened by clicking their rows in a headless
Chromium; the page times each open from its click handler to the frame after drawing (its
``data-open-ms``, docs/explore.md). Target: <= 300 ms for a 1000-step trial on 2 cores. The
server's share (the query and the JSON) is timed in-process beside it. Then a condition's
overview (target 1 s, the slowest counted) and the rating page's load per run (target 300 ms,
median; issue 34). Without the log or a
browser, the bench says so in one line and skips that part.
"""

from __future__ import annotations

import os
import statistics
import threading
import time
from pathlib import Path

from psl_repro.benches import target

TARGET_MS = 300.0  # a trial, and one run of the rating page
OVERVIEW_MS = 1000.0  # a condition's overview
DEFAULT_LOG = Path("runs/paper-seed0/log.duckdb")


def run(seed: int = 0, quick: bool = True, part=print, required: bool = False) -> None:
    """``required`` (``bench explore`` asked for by name): no log is an error (exit 2), not a skip."""
    from psl_repro.errors import UsageError
    from psl_repro.explore import browser, data, server

    db = Path(os.environ.get("PSL_REPRO_BENCH_LOG") or DEFAULT_LOG)
    if not db.is_file():
        why = (f"no paper-profile log at {db} (run `python -m psl_repro run-all`, or set "
               "PSL_REPRO_BENCH_LOG to a log)")
        if required:
            raise UsageError(f"bench explore: {why}")
        print(f"explore: skipped: {why}")
        return
    try:
        con = server.open_log(db)
    except UsageError as exc:
        if required:
            raise
        print(f"explore: skipped: {exc}")
        return
    clicks = 6 if quick else 20
    try:
        longest = con.execute("SELECT trial_id, mode, n_steps FROM trials ORDER BY n_steps DESC, mode, trial_id "
                              "LIMIT 2").fetchall()
        ids = [r[0] for r in longest]
        n_steps = longest[0][2]
        part(f"log {db}: trials {', '.join(f'{i} ({m}, {n} steps)' for i, m, n in longest)}")
        ex = server.Explorer(con)
        ms = []
        for k in range(clicks):
            t0 = time.perf_counter()
            status, body = ex.answer(f"/api/trial/{ids[k % len(ids)]}")
            ms.append((time.perf_counter() - t0) * 1e3)
            assert status == 200
        print(f"server: query + JSON of a {n_steps}-step trial: median {statistics.median(ms):6.1f} ms, "
              f"max {max(ms):6.1f} ms ({len(body) / 1e3:.0f} kB, n={clicks})")
        why = browser.missing()
        if why:
            print(f"explore: click-to-drawn skipped: {why}")
            return
        from psl_repro.explore import workbench

        httpd = server.make_server(con, "127.0.0.1", 0, explorer=workbench.Workbench(con, db),
                                   handler_class=workbench.WorkbenchHandler)
        thread = threading.Thread(target=httpd.serve_forever, kwargs={"poll_interval": 0.1}, daemon=True)
        thread.start()
        driver = browser.make_driver()
        try:
            driver.get(server.url_of(httpd))
            browser.wait_for(driver, "document.body.dataset.state === 'ready'", timeout=120)
            part(f"page loaded; clicking {clicks} times")
            drawn, parts = [], []
            for k in range(clicks + 1):  # the first click warms the page up and is not counted
                tid = ids[k % len(ids)]
                driver.execute_script("document.body.dataset.opened = ''; "
                                      f"document.getElementById('row-trial-{tid}').click();")
                browser.wait_for(driver, f"document.body.dataset.opened === 'trial:{tid}'", timeout=60, poll=0.01)
                if k:
                    drawn.append(float(driver.execute_script("return document.body.dataset.openMs")))
                    parts.append([float(x) for x in driver.execute_script(
                        "return document.body.dataset.openParts").split(",")])
            med = statistics.median(drawn)
            print(f"click to drawn, {n_steps}-step trial (fetch, parse, draw map and time panels): median "
                  f"{med:6.1f} ms, max {max(drawn):6.1f} ms (n={len(drawn)})   {target(med, TARGET_MS, 'ms')}")
            names = ("request and JSON parse", "unpack", "draw", "to the next frame")
            print("  of which (medians): " + ", ".join(
                f"{name} {statistics.median(p[i] for p in parts):.1f} ms" for i, name in enumerate(names)))
            overview(driver, con, quick, part)
        finally:
            driver.quit()
            httpd.shutdown()
            httpd.server_close()
        rating(con, quick, part)
    finally:
        con.close()


def overview(driver, con, quick: bool, part) -> None:
    """A condition's overview (all its runs on one map) from the click to the drawn map; target 1 s."""
    conds = [r[0] for r in con.execute("SELECT condition, max(n_steps) AS m FROM trials GROUP BY condition "
                                       "ORDER BY m DESC, condition").fetchall()]
    conds = conds[:3] if quick else conds
    part(f"condition overviews: {', '.join(conds)}")
    ms, parts = [], []
    for k, cond in enumerate([conds[0], *conds]):  # the first one warms up and is not counted
        driver.execute_script("document.body.dataset.overview = ''; const s = document.getElementById('f-condition'); "
                              f"s.value = '{cond}'; s.dispatchEvent(new Event('change')); "
                              "document.getElementById('overview').click();")
        browser_wait(driver, f"document.body.dataset.overview === '0:{cond}'")
        if k:
            ms.append(float(driver.execute_script("return document.body.dataset.overviewMs")))
            parts.append([float(x) for x in driver.execute_script("return document.body.dataset.overviewParts").split(",")])
    med = statistics.median(ms)
    print(f"condition overview (every run of a condition, both modes, on one map): median {med:6.1f} ms, max "
          f"{max(ms):6.1f} ms (n={len(ms)})   {target(max(ms), OVERVIEW_MS, 'ms')}")
    print(f"  of which (medians): request and JSON parse {statistics.median(p[0] for p in parts):.1f} ms, "
          f"unpack and draw {statistics.median(p[1] for p in parts):.1f} ms")


def rating(con, quick: bool, part) -> None:
    """The rating page (explore --rate): from a click on "next" to the next run drawn; target 300 ms.
    The deck's side file is a temporary one; nothing is rated."""
    import tempfile

    from psl_repro.explore import browser, rating as RT, server

    with tempfile.TemporaryDirectory() as tmp:
        deck = RT.Deck(con, "bench", 0, Path(tmp) / "bench.ratings.jsonl")
        t0 = time.perf_counter()
        for k in range(min(deck.n, 20)):
            deck.item(con, "path", k)
        per = (time.perf_counter() - t0) * 1e3 / max(1, min(deck.n, 20))
        print(f"server: one run of the rating deck (query and JSON): mean {per:6.1f} ms over {min(deck.n, 20)} runs")
        httpd = server.make_server(con, "127.0.0.1", 0, explorer=RT.RatingExplorer(con, deck),
                                   handler_class=RT.RatingHandler)
        thread = threading.Thread(target=httpd.serve_forever, kwargs={"poll_interval": 0.1}, daemon=True)
        thread.start()
        driver = browser.make_driver()
        try:
            driver.get(server.url_of(httpd))
            browser_wait(driver, "document.body.dataset.state === 'ready'")
            n = min(deck.n - 1, 10 if quick else 60)
            part(f"rating page loaded ({deck.n} runs in the deck); stepping through {n}")
            ms, parts = [], []
            for k in range(1, n + 1):
                driver.execute_script("document.getElementById('next').click()")
                browser_wait(driver, f"document.body.dataset.shown === 'path:{k}'")
                ms.append(float(driver.execute_script("return document.body.dataset.loadMs")))
                parts.append([float(x) for x in driver.execute_script("return document.body.dataset.loadParts").split(",")])
            med = statistics.median(ms)
            print(f"rating page, one run (request, parse, draw the path and its percepts): median {med:6.1f} ms, max "
                  f"{max(ms):6.1f} ms (n={len(ms)})   {target(med, TARGET_MS, 'ms')}")
            print(f"  of which (medians): request and JSON parse {statistics.median(p[0] for p in parts):.1f} ms, "
                  f"draw {statistics.median(p[1] for p in parts):.1f} ms; a {deck.n}-run deck at this pace loads "
                  f"in {deck.n * med / 1e3:.0f} s in all")
        finally:
            driver.quit()
            httpd.shutdown()
            httpd.server_close()


def browser_wait(driver, script: str) -> None:
    from psl_repro.explore import browser

    browser.wait_for(driver, script, timeout=120, poll=0.01)
