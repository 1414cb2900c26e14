"""The explorer in a real browser: headless Chromium under Selenium (issue 22, item 4).

Skips with one line when Selenium, Chromium or chromedriver is missing (``.ci/run`` installs
them; by hand: ``apt-get install chromium chromium-driver``). A screenshot is saved under
pytest's tmp dir, or in ``$PSL_REPRO_EXPLORE_SHOTS`` when set (docs/explore.md)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from psl_repro.explore import browser
from psl_repro.explore.links import view_url
from tests.explore_helpers import explore_log, start_explore, stop  # noqa: F401  (explore_log: a fixture)

MISSING = browser.missing()
pytestmark = pytest.mark.skipif(MISSING is not None, reason=MISSING or "")


@pytest.fixture(scope="module")
def page(explore_log):
    proc, url = start_explore(explore_log)
    driver = browser.make_driver()
    try:
        yield driver, url
    finally:
        driver.quit()
        stop(proc)


def _errors(driver) -> list[dict]:
    return [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]


def _load(driver, url: str) -> None:
    driver.get(url)
    browser.wait_for(driver, "document.body.dataset.state === 'ready'")


def _state(driver, col: int = 0) -> tuple[str, str, str]:
    """(step label, drawn pose, the map's pixels) of a column."""
    return driver.execute_script(
        f"const c = document.getElementById('map-{col}'); "
        f"return [document.getElementById('step-label-{col}').textContent, c.dataset.pose, c.toDataURL()];")


def _open_row(driver, kind: str, ident: int) -> None:
    driver.find_element("id", f"row-{kind}-{ident}").click()
    browser.wait_for(driver, f"document.body.dataset.opened === '{kind}:{ident}'")


def test_page_slider_compare_and_screenshot(page, tmp_path):
    from selenium.webdriver.common.keys import Keys

    driver, url = page
    _load(driver, url + "/")
    assert _errors(driver) == []
    trials = driver.execute_script("return window.__explore.trials")
    covert = next(t for t in trials if t["mode"] == "covert")
    _open_row(driver, "trial", covert["trial_id"])
    label0, pose0, pixels0 = _state(driver)
    assert label0.startswith(f"step 0 / {covert['n_steps'] - 1}")
    slider = driver.find_element("id", "slider")
    slider.send_keys(*[Keys.ARROW_RIGHT] * 40)  # the slider, moved by the keyboard like a user would
    label1, pose1, pixels1 = _state(driver)
    assert label1.startswith("step 40 / ") and pose1 != pose0 and pixels1 != pixels0
    assert "#a=trial:%d&step=40" % covert["trial_id"] in driver.current_url  # the URL holds the view
    # compare: the partner run of the same condition and repetition, overt (Figures 10 and 11)
    driver.find_element("id", "compare-toggle").click()
    browser.wait_for(driver, "document.getElementById('col-1') && document.getElementById('step-label-1').textContent")
    other = driver.execute_script("return window.__explore.views[1].d.row")
    assert other["condition"] == covert["condition"] and other["mode"] == "overt"
    assert other["repetition"] == covert["repetition"]
    assert _state(driver, 1)[0].startswith("step 40 / ")  # one time axis, one cursor
    assert f"&b=trial:{other['trial_id']}" in driver.current_url
    shots = Path(os.environ.get("PSL_REPRO_EXPLORE_SHOTS") or tmp_path)
    shots.mkdir(parents=True, exist_ok=True)
    png = shots / "explore_compare.png"
    assert driver.save_screenshot(str(png)) and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert _errors(driver) == []


def test_shared_url_opens_the_view_and_provenance_opens_the_demo(page):
    driver, url = page
    _load(driver, url + "/")
    trials = driver.execute_script("return window.__explore.trials")
    covert = next(t for t in trials if t["mode"] == "covert")
    _load(driver, view_url(covert["trial_id"], 25, base=url))
    browser.wait_for(driver, f"document.body.dataset.opened === 'trial:{covert['trial_id']}'")
    label, _, _ = _state(driver)
    assert label.startswith("step 25 / ")
    # a click on a time panel pins the step's provenance; its link opens that demonstration there
    panel = driver.find_element("css selector", "#col-0 canvas.panel[data-panel='matching']")
    driver.execute_script("""const c = arguments[0]; c.scrollIntoView({block: 'center'}); const r = c.getBoundingClientRect();
        const [L, R] = window.__explore.margins;  // the panels' value-axis and right margins
        c.dispatchEvent(new MouseEvent('click', {clientX: r.left + L + 10 / (window.__explore.views[0].n - 1) * (r.width - L - R),
                                                  clientY: r.top + r.height / 2, bubbles: true}));""", panel)
    link = browser.wait_for(driver, "document.getElementById('prov-link')")
    demo, step = int(link.get_attribute("data-demo")), int(link.get_attribute("data-step"))
    link.click()
    browser.wait_for(driver, f"document.body.dataset.opened === 'demo:{demo}'")
    assert _state(driver)[0].startswith(f"step {step} / ")
    assert f"#a=demo:{demo}&step={step}" in driver.current_url
    assert _errors(driver) == []


def test_the_api_refuses_the_browser_outside_its_routes(page):
    driver, url = page
    _load(driver, url + "/")
    got = driver.execute_async_script("""const done = arguments[arguments.length - 1];
        Promise.all(['/api/trial/999999', '/api/nothing', '/api/trials?sql=DROP', '/etc/passwd'].map(
            (u) => fetch(u).then(async (r) => [r.status, r.headers.get('content-type'), (await r.json()).error || null])))
        .then(done);""")
    assert [g[0] for g in got] == [404, 404, 200, 404]
    assert all(g[1] == "application/json" for g in got)
    assert got[0][2] == "no trial 999999 in this log" and got[1][2].startswith("no such route")
    assert got[2][2] is None  # a query string is ignored: no SQL from the browser
    # the 404s above are the browser's own network errors in the console; nothing from the page's code
    assert all("app.js" not in e["message"] for e in _errors(driver))


def test_a_page_under_another_name_gets_no_data(page):
    """DNS rebinding: a site whose name resolves to 127.0.0.1 (Chromium resolves *.localhost
    there itself) loads the server under its own origin; the server refuses that Host."""
    driver, url = page
    port = url.rsplit(":", 1)[1]
    driver.get(f"http://rebind.localhost:{port}/api/meta")
    text = driver.execute_script("return document.body.innerText")
    assert '"status":403' in text and "contexts" not in text
    _load(driver, f"http://localhost:{port}/")  # its own names still work
    assert driver.execute_script("return window.__explore.trials.length") > 0
