"""The blinded rating page (``explore --rate RATER``, docs/explore.md "Rating").

The paper judged each covert run by eye from a plot of it (Section 7, Figure 5B). This serves
the covert runs of a log to one rater, one at a time, in an order drawn from the deck seed and
the rater's name (``seeding.rating_order``), addressed only by their position in that order:
nothing the page receives names the condition, the goal, a judgement or the trial id. Answers
go to the side file beside the log (``analysis.ratings``), never into the log.

Routes (besides the page and ``/api/meta``; everything else is refused while rating):
``GET /api/rate/<round>/state``, ``GET /api/rate/<round>/<k>`` (the k-th run of the rater's
order), ``POST /api/rate/<round>/<k>`` with ``{"answer": AREA | "failed"}`` (JSON only).
"""

from __future__ import annotations

import json
import re
import threading
from pathlib import Path
from urllib.parse import urlsplit

import numpy as np

from analysis import ratings as AR
from psl_repro.explore import data
from psl_repro.explore.server import LOOPBACK, Explorer, Handler, _dumps, _error
from psl_repro.seeding import rating_order

_ROUTE = re.compile(r"^/api/rate/(path|place)/(state|\d{1,6})$")
ALLOWED = ("/api/meta",)


def _every(con) -> int:
    from psl_repro import eventlog
    from paper_figures.fig05_laser_scans import EVERY_S  # one scan per second, as Figure 5 draws them

    return max(1, int(round(EVERY_S / eventlog.step_seconds(con))))


class Deck:
    """One rater's two orders of the log's covert runs, and their answers so far."""

    def __init__(self, con, rater: str, seed: int, ratings: Path):
        self.rater, self.seed, self.file = AR.check_rater(rater), int(seed), Path(ratings)
        ids = [r[0] for r in con.execute("SELECT trial_id FROM trials WHERE mode = 'covert' AND goal_area IS NOT NULL "
                                         "ORDER BY trial_id").fetchall()]
        self.n = len(ids)
        self.order = {rnd: [ids[i] for i in rating_order(self.seed, rater, ri, self.n)]
                      for ri, rnd in enumerate(AR.ROUNDS)}
        plan = data.plan_json(con)
        self.choices = [{"value": a["name"], "label": f"{a['name']} (area {a['label']})" if a["label"] else a["name"]}
                        for a in plan["areas"] if a["goal"]]
        self.choices.append({"value": AR.FAILED, "label": "failed (reaches no goal)"})
        run = con.execute("SELECT run_id FROM runs ORDER BY started_at DESC LIMIT 1").fetchall()
        self.run_id = run[0][0] if run else None
        self.lock = threading.Lock()
        got = AR.latest(AR.read(self.file))
        mine = got[got["rater"] == rater] if len(got) else got
        self.answers = {(r["round"], int(r["trial_id"])): r["answer"] for _, r in mine.iterrows()}

    def state(self, rnd: str) -> dict:
        answers = [self.answers.get((rnd, t)) for t in self.order[rnd]]
        nxt = next((k for k, a in enumerate(answers) if a is None), None)
        return {"rater": self.rater, "round": rnd, "round_label": AR.ROUNDS[rnd], "rounds": AR.ROUNDS, "n": self.n,
                "answers": answers, "answered": sum(a is not None for a in answers), "next": nxt,
                "choices": self.choices}

    def _trial(self, rnd: str, k: int) -> int:
        if not 0 <= k < self.n:
            raise data.NotFound(f"no run {k} in this deck of {self.n}")
        return self.order[rnd][k]

    def item(self, con, rnd: str, k: int) -> dict:
        """The k-th run as the plot needs it: the dead-reckoned poses and the imagined poses of every
        step, and one generated scan a second; no row of the trials table."""
        tid = self._trial(rnd, k)
        tb = con.sql(data.STEP_SQL, params=[tid]).to_arrow_table()
        c = {n: data._numeric(tb, n) for n in ("x", "y", "theta", "place_x", "place_y", "place_theta")}
        imag = data.imagined_poses(c["x"], c["y"], c["theta"], c["place_x"], c["place_y"], c["place_theta"])
        every = _every(con)
        idx = np.arange(0, tb.num_rows, every)
        laser = data.packed(np.zeros(0))
        if len(idx):
            flat = np.asarray(tb.column("laser").combine_chunks().flatten(), dtype=np.float32).reshape(-1, data.N_SECTORS)
            laser = data.packed(np.nan_to_num(flat[idx], nan=data.LASER_RANGE))
        return {"k": k, "n": self.n, "round": rnd, "steps": int(tb.num_rows), "every": every,
                "pose": data.packed(np.column_stack([c["x"], c["y"], c["theta"]]).ravel()),
                "imagined": data.packed(imag.ravel()), "laser": laser,
                "answer": self.answers.get((rnd, tid))}

    def rate(self, rnd: str, k: int, answer: str) -> dict:
        if answer not in {c["value"] for c in self.choices}:
            raise ValueError(f"answer {answer!r}: one of {', '.join(c['value'] for c in self.choices)}")
        tid = self._trial(rnd, k)
        with self.lock:
            AR.append(self.file, AR.record(self.rater, rnd, tid, answer, k, self.seed, self.run_id))
            self.answers[(rnd, tid)] = answer
        return self.state(rnd)


class RatingExplorer(Explorer):
    """The explorer's answers, blinded: only the floor plan and the rater's deck."""

    def __init__(self, con, deck: Deck):
        super().__init__(con)
        self.deck = deck

    def answer(self, path: str) -> tuple[int, bytes]:
        m = _ROUTE.match(path)
        if m:
            rnd, what = m.groups()
            try:
                if what == "state":
                    return 200, _dumps(self.deck.state(rnd))
                with self.lock:
                    return 200, _dumps(self.deck.item(self.con, rnd, int(what)))
            except data.NotFound as exc:
                return 404, _error(404, str(exc))
        if path in ALLOWED:
            return super().answer(path)
        return 404, _error(404, f"{path}: not served while rating (the rating page is blinded; docs/explore.md)")

    def post(self, path: str, body: bytes) -> tuple[int, bytes]:
        m = _ROUTE.match(path)
        if not m or m.group(2) == "state":
            return 404, _error(404, f"no such route for POST: {path}")
        try:
            got = json.loads(body.decode("utf-8"))
            answer = got["answer"] if isinstance(got, dict) else None
            if not isinstance(answer, str):
                raise ValueError(f'expected {{"answer": AREA or "{AR.FAILED}"}}')
            return 200, _dumps(self.deck.rate(m.group(1), int(m.group(2)), answer))
        except data.NotFound as exc:
            return 404, _error(404, str(exc))
        except (ValueError, KeyError, UnicodeDecodeError) as exc:
            return 400, _error(400, f"bad answer: {exc}")


MAX_BODY = 1024


class RatingHandler(Handler):
    """The explorer's handler with the rating page at ``/`` and one write: an answer, posted as
    JSON (a cross-site form cannot send that without a refused preflight) from this page's origin."""

    def do_GET(self):  # noqa: N802
        if urlsplit(self.path).path in ("/", "/index.html"):
            self.path = "/rate"
        return super().do_GET()

    do_HEAD = do_GET

    def do_POST(self):  # noqa: N802
        try:
            if self._foreign_host():  # the Host check comes first, for every route (server.host_allowed)
                return None
            path = urlsplit(self.path).path
            origin = self.headers.get("Origin")
            host = self.headers.get("Host", "")
            name = urlsplit("//" + host).hostname or ""
            if self.server.server_address[0] in LOOPBACK and name not in LOOPBACK:  # a rebound DNS name
                return self._send(403, _error(403, f"POST to host {host!r} refused: this server answers loopback only"))
            if origin is not None and urlsplit(origin).netloc != host:
                return self._send(403, _error(403, f"POST from another origin refused: {origin}"))
            if (self.headers.get("Content-Type") or "").split(";")[0].strip() != "application/json":
                return self._send(415, _error(415, "an answer is posted as application/json"))
            try:
                length = int(self.headers.get("Content-Length") or 0)
            except ValueError:
                length = -1
            if not 0 < length <= MAX_BODY:
                return self._send(400, _error(400, f"body of 1..{MAX_BODY} bytes expected"))
            status, body = self.explorer.post(path, self.rfile.read(length))
            return self._send(status, body)
        except (BrokenPipeError, ConnectionResetError):
            return None
