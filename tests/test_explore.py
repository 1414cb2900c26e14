"""The explorer's server and JSON (no browser), its bad input, and the command-line views that
agree with it: ``trial``'s three judgements, ``replay``'s frames, ``simulate`` (issue 22).

Set PSL_REPRO_EXPLORE_LOG to an existing quick-profile log to skip the session's run-all while
iterating on these tests (docs/explore.md)."""

from __future__ import annotations

import json
import socket
import urllib.error
import urllib.request

import numpy as np
import pytest

from tests.conftest import cli
from tests.explore_helpers import explore_log, start_explore, stop  # noqa: F401  (explore_log: a fixture)


@pytest.fixture(scope="module")
def server(explore_log):
    proc, url = start_explore(explore_log)
    yield url
    if proc.poll() is None:
        stop(proc)


def get(url: str, method: str = "GET"):
    req = urllib.request.Request(url, method=method)
    try:
        with urllib.request.urlopen(req, timeout=60) as r:
            return r.status, r.headers.get("Content-Type"), r.read()
    except urllib.error.HTTPError as exc:
        return exc.code, exc.headers.get("Content-Type"), exc.read()


def get_json(url: str):
    status, ctype, body = get(url)
    assert ctype == "application/json", (url, ctype)
    return status, json.loads(body)


# ---------------------------------------------------------------- routes
def test_page_and_meta(server, explore_log):
    status, ctype, body = get(server + "/")
    assert status == 200 and ctype.startswith("text/html") and b"/static/app.js" in body
    assert get(server + "/static/app.js")[0] == 200
    status, meta = get_json(server + "/api/meta")
    assert status == 200
    assert meta["contexts"] == ["GoOut", "ToKitchen", "ToTV"] and meta["dt"] == pytest.approx(0.05)
    assert len(meta["sector_centres"]) == 20
    plan = meta["plan"]
    assert plan["walls"] and {a["name"] for a in plan["areas"] if a["goal"]} == {"kitchen", "tv", "elevator"}
    assert plan["rooms"], "rooms come from the log's map (or the packaged apartment's, docs/explore.md)"


def test_trial_list_matches_the_log(server, explore_log):
    import duckdb

    _, trials = get_json(server + "/api/trials")
    con = duckdb.connect(str(explore_log), read_only=True)
    try:
        want = con.execute("SELECT trial_id, mode, place_outcome, n_steps FROM trials ORDER BY trial_id").fetchall()
    finally:
        con.close()
    got = list(zip(trials["trial_id"], trials["mode"], trials["place_outcome"], trials["n_steps"]))
    assert got == [tuple(r) for r in want]
    assert set(trials["lambda_mode"]) == {"1.0/0.1"}  # Section 4.3: λ = 1 for the goal, 0.1 for the others


def _covert_trial(server) -> int:
    _, trials = get_json(server + "/api/trials")
    return next(i for i, m in zip(trials["trial_id"], trials["mode"]) if m == "covert")


def test_trial_arrays_and_the_derived_imagined_pose(server, explore_log):
    import duckdb

    from psl_repro.explore.data import unpack

    tid = _covert_trial(server)
    status, d = get_json(server + f"/api/trial/{tid}")
    assert status == 200 and d["row"]["mode"] == "covert"
    n = d["row"]["n_steps"]
    st = {k: unpack(v) for k, v in d["steps"].items()}
    laser = unpack(d["laser"])
    assert d["n"] == n and list(st["step"]) == list(range(n))
    assert len(laser) == 20 * n
    assert set(d["signals"]) == {"GoOut", "ToKitchen", "ToTV"}
    assert all(len(unpack(s["delta"])) == n for s in d["signals"].values())
    # step 0: the true start pose; step t: row t-1's imagined place and the demonstration's heading there
    assert st["imag_x"][0] == pytest.approx(d["row"]["start_x"], abs=1e-3)
    con = duckdb.connect(str(explore_log), read_only=True)
    try:
        want_gamma = con.execute("SELECT gamma FROM context_signals WHERE trial_id = ? AND context = 'ToTV' "
                                 "ORDER BY step", [tid]).fetchnumpy()["gamma"]
        assert unpack(d["signals"]["ToTV"]["gamma"]) == pytest.approx(want_gamma, abs=1e-6)
        checked = 0
        for t in (1, n // 3, n // 2, n - 1):
            demo, dstep = st["source_demo_id"][t - 1], st["source_step"][t - 1]
            if np.isnan(demo):
                assert np.isnan(st["imag_x"][t])
                continue
            x, y, th, las = con.execute("SELECT x, y, theta, laser FROM demo_events WHERE demo_id = ? AND step = ?",
                                        [int(demo), int(dstep)]).fetchall()[0]
            assert (st["imag_x"][t], st["imag_y"][t], st["imag_theta"][t]) == pytest.approx((x, y, th), abs=1e-3)
            # covert: the step's logged laser is the percept recorded there (docs/psl.md), drawn at that pose
            assert laser[20 * t: 20 * t + 20] == pytest.approx(np.minimum(las, 16.0), abs=1e-4)
            checked += 1
        assert checked >= 2
    finally:
        con.close()


def test_demo_route(server):
    from psl_repro.explore.data import unpack

    status, d = get_json(server + "/api/demo/1")
    assert status == 200 and d["kind"] == "demo" and len(unpack(d["laser"])) == 20 * d["n"] == 20 * d["row"]["n_steps"]


@pytest.mark.parametrize("path,status", [
    ("/api/trial/999999", 404), ("/api/demo/424242", 404), ("/api/trial/abc", 404),
    ("/api/trial/1;DROP TABLE trials", 404), ("/api/query?sql=SELECT+1", 404), ("/api/", 404),
    ("/etc/passwd", 404), ("/static/../server.py", 404), ("/api/trial/99999999999999999999", 404),
])
def test_api_refuses_anything_outside_its_routes(server, path, status):
    code, ctype, body = get(server + urllib.request.quote(path, safe="/?=+;"))
    assert code == status and ctype == "application/json"
    assert "error" in json.loads(body)


def test_writes_are_refused(server):
    for method in ("POST", "PUT", "DELETE"):
        code, ctype, body = get(server + "/api/trials", method)
        assert code == 405 and "only reads" in json.loads(body)["error"]


# ---------------------------------------------------------------- bad input, Ctrl-C
def _one_line_exit_2(proc, needle: str):
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in proc.stderr, proc.stderr


@pytest.fixture()
def never_serve(monkeypatch):
    """explore runs in this process (``cli``): a bad option must stop it before it serves, and a
    server that starts serving is a failure, not a hang."""
    from http.server import ThreadingHTTPServer

    def served(self, *a, **k):
        raise AssertionError("explore started serving")

    monkeypatch.setattr(ThreadingHTTPServer, "serve_forever", served)


def test_missing_and_corrupt_logs(tmp_path, never_serve):
    _one_line_exit_2(cli("explore", "--db", str(tmp_path / "nope.duckdb"), check=False), "no such log file")
    bad = tmp_path / "bad.duckdb"
    bad.write_bytes(b"this is not a database" * 100)
    _one_line_exit_2(cli("explore", "--db", str(bad), check=False), "bad.duckdb")


def test_remote_host_needs_allow_remote(explore_log, never_serve):
    _one_line_exit_2(cli("explore", "--db", str(explore_log), "--host", "0.0.0.0", check=False), "--allow-remote")


def test_port_in_use(explore_log, never_serve):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen(1)
        port = s.getsockname()[1]
        _one_line_exit_2(cli("explore", "--db", str(explore_log), "--port", str(port), check=False), "in use")
    _one_line_exit_2(cli("explore", "--db", str(explore_log), "--port", "70000", check=False), "--port")


def test_ctrl_c_stops_cleanly(explore_log):
    proc, url = start_explore(explore_log)
    assert get(url + "/api/meta")[0] == 200
    code, err = stop(proc)
    assert code == 130 and "Traceback" not in err and err.strip() == "interrupted"


# ---------------------------------------------------------------- trial, replay, simulate (item 6)
def test_trial_line_names_all_three_judgements():
    from psl_repro.single import outcome_line

    row = {"condition": "bed-kitchen", "mode": "covert", "outcome": "failed", "reached_goal": None,
           "goal_time_s": None, "n_steps": 400, "end_reason": "rest", "wall_seconds": 1.0,
           "place_outcome": "correct", "place_goal": "kitchen", "place_time_s": 17.25,
           "sensory_outcome": "wrong_goal", "sensory_goal": "tv", "sensory_time_s": 12.5}
    line = outcome_line(row, 3)
    assert line.startswith("bed-kitchen covert seed 3: failed (reached no goal; ")
    assert "imagined place: correct (kitchen at 17.25 s)" in line and "sensory: wrong_goal (tv at 12.50 s)" in line


def test_replay_defaults_to_every_step_at_real_time():
    from psl_repro.replay import frame_steps

    idx, fps = frame_steps(439)
    assert list(idx) == list(range(439)) and fps == pytest.approx(20.0)
    idx, fps = frame_steps(439, 44)
    assert len(idx) == 44 and idx[0] == 0 and idx[-1] == 438
    assert len(idx) / fps == pytest.approx(439 * 0.05)  # thinned, it still lasts as long as the trial


def test_replay_draws_the_imagined_track(explore_log, tmp_path, server):
    from PIL import Image

    tid = _covert_trial(server)
    gif = tmp_path / "t.gif"
    proc = cli("replay", "--db", str(explore_log), "--trial", str(tid), "--gif", str(gif), "--frames", "6")
    assert "6 frames" in proc.stdout
    im = Image.open(gif)
    assert im.n_frames == 6
    im.seek(5)
    last = np.asarray(im.convert("RGB")).astype(int)
    im.seek(0)
    first = np.asarray(im.convert("RGB")).astype(int)
    assert (np.abs(last - first).sum(axis=2) > 60).sum() > 200  # the track and robot moved


def test_simulate_from_a_demo_and_from_a_scan_file(explore_log, tmp_path):
    out = tmp_path / "sim" / "simulation.csv"  # simulate --out DIR writes DIR/simulation.csv
    proc = cli("simulate", "--db", str(explore_log), "--goal", "ToKitchen", "--start-demo", "5",
                   "--steps", "60", "--seed", "1", "--out", str(out.parent))
    assert "covert simulation towards ToKitchen" in proc.stdout and "steps per demonstration: demo " in proc.stdout
    assert "  imagined place: " in proc.stdout  # the place judgement, from the log's floor plan
    import pandas as pd

    df = pd.read_csv(out)
    assert 2 <= len(df) <= 61 and np.isnan(df["u_ang"][0]) and (df["source_demo_id"][1:] >= 1).all()
    again = cli("simulate", "--db", str(explore_log), "--goal", "ToKitchen", "--start-demo", "5",
                    "--steps", "60", "--seed", "1")
    assert again.stdout.splitlines()[0] == proc.stdout.splitlines()[0]  # same seed, same simulation
    scan = tmp_path / "scan.txt"
    scan.write_text(", ".join(f"{v:.3f}" for v in df.filter(like="laser_").iloc[0]))
    by_scan = cli("simulate", "--db", str(explore_log), "--goal", "GoOut", "--start-scan", str(scan),
                      "--steps", "30")
    assert "towards GoOut" in by_scan.stdout and "scan.txt" in by_scan.stdout


def test_simulate_bad_input(explore_log, tmp_path):
    short = tmp_path / "short.txt"
    short.write_text("1 2 3")
    _one_line_exit_2(cli("simulate", "--db", str(explore_log), "--goal", "ToKitchen", "--start-scan",
                             str(short), check=False), "expected 20 sector ranges")
    _one_line_exit_2(cli("simulate", "--db", str(explore_log), "--goal", "Nowhere", check=False),
                     "not a context or behaviour")
    _one_line_exit_2(cli("simulate", "--db", str(explore_log), "--goal", "ToTV", "--start-demo", "999",
                             check=False), "no such demonstration")


def test_view_urls_are_what_the_page_reads():
    from psl_repro.explore.links import view_url

    assert view_url(248) == "http://127.0.0.1:8765/#a=trial:248&step=0"
    assert view_url(12, 40, compare=3, base="http://localhost:9000") == "http://localhost:9000/#a=trial:12&step=40&b=trial:3"
    assert view_url(5, 7, kind="demo").endswith("#a=demo:5&step=7")
    with pytest.raises(ValueError):
        view_url(1, kind="sql")


# ---------------------------------------------------------------- the Host check, short 500s (issue 33)
def _with_host(url: str, host: str | None, path: str = "/api/meta"):
    import http.client
    from urllib.parse import urlsplit

    u = urlsplit(url)
    c = http.client.HTTPConnection(u.hostname, u.port, timeout=60)
    try:
        c.putrequest("GET", path, skip_host=True)
        if host is not None:
            c.putheader("Host", host.format(port=u.port))
        c.endheaders()
        r = c.getresponse()
        return r.status, r.read()
    finally:
        c.close()


@pytest.mark.parametrize("host,status", [
    ("evil.example", 403), ("evil.example:{port}", 403), ("127.0.0.1.evil.example:{port}", 403),
    ("127.0.0.1:1", 403), (None, 403), ("127.0.0.1:{port}", 200), ("localhost:{port}", 200),
    ("[::1]:{port}", 200),
])
def test_a_foreign_host_header_is_refused(server, host, status):
    code, body = _with_host(server, host)
    assert code == status, (host, body[:200])
    if status == 403:
        assert json.loads(body)["status"] == 403 and b"trials" not in body


@pytest.mark.parametrize("header,host,allow,ok", [
    ("myhost:8765", "myhost", True, True), ("myhost:8765", "myhost", False, False),
    ("10.1.2.3:8765", "0.0.0.0", True, True), ("evil.example:8765", "0.0.0.0", True, False),
    ("10.1.2.3:8765", "10.1.2.3", True, True), ("10.1.2.4:8765", "10.1.2.3", True, False),
    ("localhost.:8765", "127.0.0.1", False, True), ("localhost:80", "127.0.0.1", False, False),
    ("localhost:8765 x", "127.0.0.1", False, False),
])
def test_host_allowed_with_allow_remote(header, host, allow, ok):
    from psl_repro.explore.server import host_allowed

    assert host_allowed(header, host, 8765, allow) is ok


def test_a_500_names_neither_the_log_nor_duckdbs_text(explore_log, tmp_path, capfd):
    import shutil
    import threading

    from psl_repro.explore.server import make_server, open_log, url_of

    log = shutil.copy(explore_log, tmp_path / "secret-name.duckdb")
    con = open_log(log)
    httpd = make_server(con, "127.0.0.1", 0)
    t = threading.Thread(target=httpd.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True)
    t.start()
    try:
        con.close()  # every query now fails inside DuckDB
        code, ctype, body = get(url_of(httpd) + "api/trials")
    finally:
        httpd.shutdown()
        httpd.server_close()
    assert code == 500 and ctype == "application/json"
    msg = json.loads(body)["error"]
    assert "secret-name" not in msg and "Error" not in msg and "terminal" in msg
    assert "/api/trials" in capfd.readouterr().err  # the detail is on the server's stderr


# ---------------------------------------------------------------- the working routes (issue 34)
def test_workbench_routes(server, explore_log):
    import io

    import duckdb
    import pandas as pd

    from psl_repro.explore.data import unpack

    status, logs = get_json(server + "/api/logs")
    assert status == 200 and [g["db"] for g in logs] == [str(explore_log)] and logs[0]["learner"] == "psl"
    _, trials = get_json(server + "/api/trials")
    assert all(isinstance(s, str) for s in trials["seed"])  # 63-bit seeds as text: exact in JavaScript
    con = duckdb.connect(str(explore_log), read_only=True)
    try:
        cond = con.execute("SELECT condition FROM trials ORDER BY trial_id LIMIT 1").fetchall()[0][0]
        runs = con.execute("SELECT trial_id, n_steps, seed FROM trials WHERE condition = ? ORDER BY mode, repetition, "
                           "trial_id", [cond]).fetchall()
        tid, n, seed = runs[0]
        gamma = con.execute("SELECT gamma FROM context_signals WHERE trial_id = ? AND context = 'ToTV' ORDER BY step",
                            [tid]).fetchnumpy()["gamma"]
    finally:
        con.close()
    assert str(seed) == trials["seed"][trials["trial_id"].index(tid)]
    status, ov = get_json(server + f"/api/overview/{cond}")
    assert status == 200 and ov["runs"]["trial_id"] == [r[0] for r in runs]
    assert np.diff(ov["offsets"]).tolist() == [r[1] for r in runs] and len(unpack(ov["path"])) == 2 * ov["offsets"][-1]
    assert get_json(server + "/api/overview/nowhere-else")[0] == 404
    status, ctype, body = get(server + f"/api/trial/{tid}/steps.csv")
    assert status == 200 and ctype.startswith("text/csv")
    df = pd.read_csv(io.BytesIO(body))
    assert len(df) == n and list(df["step"]) == list(range(n)) and "laser_19" in df and "imag_x" in df
    assert df["gamma_ToTV"].to_numpy() == pytest.approx(gamma)
    assert get(server + "/api/trial/999999/steps.csv")[0] == 404
    assert get_json(server + "/api/log/1/trials")[0] == 404  # one log given
    status, rt = get_json(server + "/api/ratings")
    assert status == 200 and rt["available"] is False
