"""``bench explore``: the explorer's time from a click on a trial to the trial drawn (issue 22).

On the paper profile's log (``runs/paper-seed0/log.duckdb``, or ``$PSL_REPRO_BENCH_LOG``), the
longest trials (1000 steps, the step limit) are opened by clicking their rows in a headless
Chromium; the page times each open from its click handler to the frame after drawing (its
``data-open-ms``, docs/explore.md). Target: <= 300 ms for a 1000-step trial on 2 cores. The
server's share (the query and the JSON) is timed in-process beside it. Without the log or a
browser, the bench says so in one line and skips that part.
"""

from __future__ import annotations

import os
import statistics
import threading
import time
from pathlib import Path

from psl_repro.benches import target

TARGET_MS = 300.0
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
        httpd = server.make_server(con, "127.0.0.1", 0)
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
        finally:
            driver.quit()
            httpd.shutdown()
            httpd.server_close()
    finally:
        con.close()
