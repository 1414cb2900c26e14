"""The explorer's working routes beside the basic ones of ``server`` (docs/explore.md): a
condition's overview, a trial's steps as CSV, a second log to compare with (``explore --db A
--db B``) and the agreement of the log's ratings; and ``serve``, which starts the explorer or,
with ``--rate``, the blinded rating page (explore/rating.py).

Routes: ``/api/logs``; ``/api/log/1/...`` (the second log's meta, trials, demos, trial, demo,
overview); ``/api/overview/<condition>``; ``/api/trial/<id>/steps.csv``; ``/api/ratings``.
"""

from __future__ import annotations

import io
import json
import os
import re
from pathlib import Path
from urllib.parse import urlsplit

import numpy as np

from psl_repro.errors import UsageError
from psl_repro.explore import data
from psl_repro.explore.server import Explorer, Handler, _dumps, _error, check_host, make_server, open_log, url_of

_OVERVIEW = re.compile(r"^/api/overview/([A-Za-z0-9_-]{1,64})$")
_CSV = re.compile(r"^/api/trial/(\d{1,10})/steps\.csv$")
_OTHER = re.compile(r"^/api/log/(\d)(/.*)$")


def overview_json(con, condition: str) -> dict:
    """Every run of one condition (both modes) on one map: per run its id, mode, repetition and
    outcomes, and its path and imagined places as packed float32 ``x, y`` pairs, run after run
    (``offsets[i]`` .. ``offsets[i+1]`` steps)."""
    have = [r[0] for r in con.execute("SELECT DISTINCT condition FROM trials").fetchall()]
    if condition not in have:
        raise data.NotFound(f"no condition {condition} in this log")
    tb = con.sql("SELECT trial_id, mode, repetition, outcome, place_outcome, sensory_outcome, n_steps FROM trials "
                 "WHERE condition = ? ORDER BY mode, repetition, trial_id", params=[condition]).to_arrow_table()
    runs = data._columns(tb)
    ev = con.sql("SELECT e.trial_id, e.step, e.x, e.y, e.place_x, e.place_y FROM trial_events e "
                 "JOIN trials t USING (trial_id) WHERE t.condition = ? ORDER BY e.trial_id, e.step",
                 params=[condition]).to_arrow_table()
    tid = data._numeric(ev, "trial_id").astype(np.int64)
    order = {t: i for i, t in enumerate(runs["trial_id"])}
    # runs in the list's order; rows of one run stay together and in step order
    rank = np.array([order[t] for t in tid], dtype=np.int64) if len(tid) else np.zeros(0, np.int64)
    sort = np.argsort(rank, kind="stable")
    counts = np.bincount(rank, minlength=len(order)) if len(rank) else np.zeros(len(order), np.int64)
    xy = lambda a, b: data.packed(np.column_stack([data._numeric(ev, a)[sort], data._numeric(ev, b)[sort]]).ravel())  # noqa: E731
    return {"condition": condition, "runs": runs, "offsets": np.r_[0, np.cumsum(counts)].astype(int).tolist(),
            "path": xy("x", "y"), "place": xy("place_x", "place_y")}


def steps_csv(con, trial_id: int) -> bytes:
    """A trial's steps as the log holds them (trial_events, the derived imagined pose, λ, δ, γ per
    context), one row a step, laser sectors as laser_0 .. laser_19."""
    data._row(con, "trials", "trial_id", trial_id, "trial")
    ev = con.sql("SELECT * EXCLUDE (laser) FROM trial_events WHERE trial_id = ? ORDER BY step",
                 params=[trial_id]).df()
    las = con.sql("SELECT laser FROM trial_events WHERE trial_id = ? ORDER BY step", params=[trial_id]).to_arrow_table()
    lz = np.asarray(las.column("laser").combine_chunks().flatten(), dtype=float).reshape(-1, data.N_SECTORS) \
        if las.num_rows else np.zeros((0, data.N_SECTORS))
    tb = con.sql(data.STEP_SQL, params=[trial_id]).to_arrow_table()
    c = {n: data._numeric(tb, n) for n in ("x", "y", "theta", "place_x", "place_y", "place_theta")}
    imag = data.imagined_poses(c["x"], c["y"], c["theta"], c["place_x"], c["place_y"], c["place_theta"])
    ev["imag_x"], ev["imag_y"], ev["imag_theta"] = imag[:, 0], imag[:, 1], imag[:, 2]
    for i in range(data.N_SECTORS):
        ev[f"laser_{i}"] = lz[:, i]
    sig = con.sql('SELECT step, context, "lambda", delta, gamma FROM context_signals WHERE trial_id = ? '
                  "ORDER BY step, context", params=[trial_id]).df()
    if len(sig):
        wide = sig.pivot(index="step", columns="context", values=["lambda", "delta", "gamma"])
        wide.columns = [f"{v}_{c}" for v, c in wide.columns]
        ev = ev.merge(wide, left_on="step", right_index=True, how="left")
    buf = io.StringIO()
    ev.to_csv(buf, index=False)
    return buf.getvalue().encode()


class Workbench(Explorer):
    """The explorer of one log, with a second log to compare with and the log's ratings."""

    def __init__(self, con, db: Path, others: list[Explorer] = (), dbs: list[Path] = (), ratings: Path | None = None):
        super().__init__(con)
        self.db, self.others, self.dbs, self.ratings = Path(db), list(others), [Path(db), *dbs], ratings

    def logs_json(self) -> list[dict]:
        out = []
        for i, ex in enumerate([self, *self.others]):
            with ex.lock:
                run = ex.con.execute("SELECT run_id, seed, config_json FROM runs ORDER BY started_at DESC LIMIT 1").fetchall()
                n = ex.con.execute("SELECT count(*) FROM trials").fetchall()[0][0]
            try:  # the learner named by the run's configuration; runs before it existed used PSL
                learner = json.loads(run[0][2] or "{}").get("learner", "psl") if run else None
            except ValueError:
                learner = None
            out.append({"index": i, "name": self.dbs[i].parent.name + "/" + self.dbs[i].name, "db": str(self.dbs[i]),
                        "run_id": run[0][0] if run else None, "seed": run[0][1] if run else None,
                        "learner": learner, "n_trials": n})
        return out

    def ratings_json(self) -> dict:
        from analysis import ratings as AR

        with self.lock:
            s = AR.summary(self.con, self.db, self.ratings)
        if s is None:
            return {"available": False, "file": str(self.ratings or AR.ratings_path(self.db))}
        nan = lambda v: None if isinstance(v, float) and not np.isfinite(v) else v  # noqa: E731
        rows = lambda df: [{k: nan(v) for k, v in r.items()} for r in df.to_dict("records")]  # noqa: E731
        return {"available": True, "file": s["file"], "raters": s["raters"], "deck": s["deck"],
                "split": rows(s["split"]), "kappa": rows(s["kappa"]), "describe": AR.describe()}

    def answer(self, path: str) -> tuple[int, bytes]:
        try:
            if path == "/api/logs":
                return 200, _dumps(self.logs_json())
            if path == "/api/ratings":
                return 200, _dumps(self.ratings_json())
            m = _OVERVIEW.match(path)
            if m:
                with self.lock:
                    return 200, _dumps(overview_json(self.con, m.group(1)))
            m = _OTHER.match(path)
            if m:
                i = int(m.group(1))
                if not 1 <= i <= len(self.others):
                    raise data.NotFound(f"no log {i}: explore was given {1 + len(self.others)} log(s)")
                return self.others[i - 1].answer("/api" + m.group(2))
        except data.NotFound as exc:
            return 404, _error(404, str(exc))
        return super().answer(path)

    def csv(self, path: str) -> tuple[int, bytes] | None:
        m = _CSV.match(path)
        if not m:
            return None
        try:
            with self.lock:
                return 200, steps_csv(self.con, int(m.group(1)))
        except data.NotFound as exc:
            return 404, _error(404, str(exc))


class OtherLog(Explorer):
    """A second log's routes (``/api/log/1/...``): the basic ones and its overviews."""

    def answer(self, path: str) -> tuple[int, bytes]:
        m = _OVERVIEW.match(path)
        if m:
            try:
                with self.lock:
                    return 200, _dumps(overview_json(self.con, m.group(1)))
            except data.NotFound as exc:
                return 404, _error(404, str(exc))
        return super().answer(path)


class WorkbenchHandler(Handler):
    def do_GET(self):  # noqa: N802
        path = urlsplit(self.path).path
        if path.endswith(".csv") and path.startswith("/api/"):
            if self._foreign_host():  # the Host check comes first, for every route (server.host_allowed)
                return None
            try:
                got = self.explorer.csv(path)
                if got is not None:
                    status, body = got
                    return self._send(status, body, "text/csv; charset=utf-8" if status == 200 else "application/json")
            except (BrokenPipeError, ConnectionResetError):
                return None
        return super().do_GET()

    do_HEAD = do_GET


def _writable(path: Path) -> None:
    ok = (path.is_file() and os.access(path, os.W_OK)) if path.exists() else \
        (path.parent.is_dir() and os.access(path.parent, os.W_OK))
    if not ok:
        raise UsageError(f"--ratings {path}: cannot write there (a read-only folder?); pass --ratings FILE elsewhere")


def serve(dbs: list[Path], host: str = "127.0.0.1", port: int = 8765, allow_remote: bool = False,
          verbose: bool = False, rate: str | None = None, rate_seed: int = 0, ratings: Path | None = None,
          say=print) -> None:
    """Serve the explorer on ``dbs`` (one or two logs) or, with ``rate``, the rating page of the
    first, until Ctrl-C (KeyboardInterrupt propagates: the command line exits 130)."""
    from analysis import ratings as AR

    check_host(host, allow_remote)
    dbs = [Path(d) for d in dbs]
    if len(dbs) > 2:
        raise UsageError(f"--db given {len(dbs)} times: the explorer compares at most two logs")
    if rate is not None:
        if len(dbs) > 1:
            raise UsageError("--rate: rates one log; give one --db")
        try:
            AR.check_rater(rate)
        except ValueError as exc:
            raise UsageError(f"--rate: {exc}") from None
    side = Path(ratings) if ratings is not None else AR.ratings_path(dbs[0])
    if rate is not None:
        _writable(side)
    cons = []
    try:
        for db in dbs:
            cons.append(open_log(db))
        if rate is not None:
            from psl_repro.explore.rating import Deck, RatingExplorer, RatingHandler

            deck = Deck(cons[0], rate, rate_seed, side)
            if not deck.n:
                raise UsageError(f"{dbs[0]}: holds no covert runs with a goal to rate")
            explorer, handler = RatingExplorer(cons[0], deck), RatingHandler
        else:
            explorer = Workbench(cons[0], dbs[0], [OtherLog(c) for c in cons[1:]], dbs[1:], ratings)
            handler = WorkbenchHandler
        httpd = make_server(cons[0], host, port, verbose, allow_remote, explorer=explorer, handler_class=handler)
        try:
            n = cons[0].execute("SELECT count(*) FROM trials").fetchall()[0][0]
            if rate is not None:
                st = deck.state("path")
                say(f"explore: rating {dbs[0]} as {rate} ({deck.n} covert runs, {st['answered']} rated in round 1; "
                    f"answers to {side}) at {url_of(httpd)}  (Ctrl-C stops)", flush=True)
            else:
                also = "".join(f" and {d}" for d in dbs[1:])
                say(f"explore: {dbs[0]} ({n} trials){also} at {url_of(httpd)}  (Ctrl-C stops)", flush=True)
            httpd.serve_forever(poll_interval=0.2)
        finally:
            httpd.server_close()
    finally:
        for c in cons:
            c.close()
