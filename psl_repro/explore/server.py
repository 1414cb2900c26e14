"""The explorer's HTTP server: the standard library's ThreadingHTTPServer over one read-only
DuckDB connection (docs/explore.md).

It serves the page (package data under ``static/``) and a few JSON routes; nothing else. No SQL
and no file path comes from the browser: the routes take integer ids only. Any other path,
method or id is answered with a JSON error (404, 405 or 400), never a traceback. A request
whose Host header names another origin is refused with 403 (:func:`host_allowed`: a page on
another site cannot read a loopback server through DNS rebinding), and a 500 says only that
the server failed; the detail goes to the server's stderr.
"""

from __future__ import annotations

import gzip
import ipaddress
import json
import re
import sys
import threading
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from pathlib import Path
from urllib.parse import urlsplit

from psl_repro.errors import UsageError
from psl_repro.explore import data

#: static files by URL path -> (file name under static/, content type)
STATIC = {
    "/": ("index.html", "text/html; charset=utf-8"),
    "/index.html": ("index.html", "text/html; charset=utf-8"),
    "/static/app.js": ("app.js", "text/javascript; charset=utf-8"),
    "/static/style.css": ("style.css", "text/css; charset=utf-8"),
    "/rate": ("rate.html", "text/html; charset=utf-8"),  # the rating page (explore/rating.py)
    "/static/rate.js": ("rate.js", "text/javascript; charset=utf-8"),
    "/static/plan.js": ("plan.js", "text/javascript; charset=utf-8"),
}
ROUTES = ("/api/meta", "/api/trials", "/api/demos", "/api/trial/<id>", "/api/demo/<id>")
_ITEM = re.compile(r"^/api/(trial|demo)/(-?\d{1,12})$")
LOOPBACK = {"127.0.0.1", "localhost", "::1"}


def open_log(path: Path):
    """A read-only connection to a log that ``analyze`` opens too (checked whole, with trials:
    eventlog.open_checked); otherwise one line (UsageError)."""
    from psl_repro import eventlog

    con = eventlog.open_checked(path, "explore", ("trials",))
    try:
        data.plan_json(con)  # the map must rebuild from maps.source before anything is served
    except UsageError:
        con.close()
        raise
    except Exception as exc:  # a log that opens but whose contents do not read
        con.close()
        raise UsageError(f"{path}: cannot read as a psl_repro log ({type(exc).__name__}: "
                         f"{str(exc).splitlines()[0] if str(exc) else ''})") from None
    return con


class Explorer:
    """The log and the JSON it answers with; thread-safe (one lock around the connection)."""

    def __init__(self, con):
        self.con = con
        self.lock = threading.Lock()
        self._cache: dict[str, bytes] = {}

    def answer(self, path: str) -> tuple[int, bytes]:
        """(status, JSON body) for an /api/ path."""
        try:
            if path in ("/api/meta", "/api/trials", "/api/demos"):
                if path not in self._cache:
                    fn = {"/api/meta": data.meta_json, "/api/trials": data.trials_json,
                          "/api/demos": data.demos_json}[path]
                    with self.lock:
                        self._cache[path] = _dumps(fn(self.con))
                return 200, self._cache[path]
            m = _ITEM.match(path)
            if m:
                kind, ident = m.group(1), int(m.group(2))
                with self.lock:
                    body = (data.trial_json if kind == "trial" else data.demo_json)(self.con, ident)
                return 200, _dumps(body)
        except data.NotFound as exc:
            return 404, _error(404, str(exc))
        return 404, _error(404, f"no such route: {path} (routes: {', '.join(ROUTES)})")


def _dumps(obj) -> bytes:
    return json.dumps(obj, separators=(",", ":"), allow_nan=False).encode()


def _error(status: int, message: str) -> bytes:
    return _dumps({"error": message, "status": status})


WILDCARD = {"0.0.0.0", "::", ""}


def host_allowed(header: str | None, host: str, port: int, allow_remote: bool) -> bool:
    """Whether a request's Host header names this server's own origin: ``127.0.0.1``,
    ``localhost`` or ``[::1]`` at ``port``, and with ``allow_remote`` the ``--host`` it listens
    on (on a wildcard address, any IP literal or this machine's name). A name chosen by another
    site (DNS rebinding) is refused."""
    if not header:
        return False
    m = re.fullmatch(r"(\[[0-9a-fA-F:.]+\]|[^:\[\]]+)(?::(\d{1,5}))?", header.strip())
    if m is None or int(m.group(2) or 80) != port:
        return False
    name = m.group(1).strip("[]").lower().rstrip(".")
    if name in LOOPBACK:
        return True
    if not allow_remote:
        return False
    if name == host.strip("[]").lower():
        return True
    if host in WILDCARD:
        try:
            ipaddress.ip_address(name)
            return True
        except ValueError:
            import socket

            return name in {socket.gethostname().lower(), socket.getfqdn().lower()}
    return False


class Handler(BaseHTTPRequestHandler):
    server_version = "psl_repro-explore"
    explorer: Explorer  # set on the subclass made by make_server
    quiet = True
    allow_remote = False  # set by make_server, with the --host it was given
    host = "127.0.0.1"

    def _foreign_host(self) -> bool:
        """Answer 403 when the Host header is not this server's own origin (True: refused)."""
        port = self.server.server_address[1]
        if host_allowed(self.headers.get("Host"), self.host, port, self.allow_remote):
            return False
        self._send(403, _error(403, "this server answers its own address only (Host header refused)"))
        return True

    def log_message(self, format, *args):  # noqa: A002  (no access log on the terminal)
        if not self.quiet:
            super().log_message(format, *args)

    def _send(self, status: int, body: bytes, ctype: str = "application/json") -> None:
        gz = len(body) > 2048 and "gzip" in self.headers.get("Accept-Encoding", "")
        if gz:
            body = gzip.compress(body, compresslevel=1)
        self.send_response(status)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.send_header("X-Content-Type-Options", "nosniff")
        if gz:
            self.send_header("Content-Encoding", "gzip")
        self.end_headers()
        if self.command != "HEAD":
            self.wfile.write(body)

    def do_GET(self):  # noqa: N802
        try:
            if self._foreign_host():
                return None
            path = urlsplit(self.path).path
            if path in STATIC:
                name, ctype = STATIC[path]
                body = resources.files("psl_repro.explore").joinpath("static", name).read_bytes()
                return self._send(200, body, ctype)
            if path.startswith("/api/"):
                status, body = self.explorer.answer(path)
                return self._send(status, body)
            return self._send(404, _error(404, f"no such page: {path} (the page is /, the data under /api/)"))
        except (BrokenPipeError, ConnectionResetError):
            return None
        except Exception as exc:  # never a traceback to the browser or the terminal
            print(f"explore: {self.path}: {type(exc).__name__}: {exc}", file=sys.stderr)
            try:  # no log path nor DuckDB text to the browser
                self._send(500, _error(500, "the server failed to answer this request (the detail is on its terminal)"))
            except OSError:
                pass

    do_HEAD = do_GET

    def _refuse(self):
        if self._foreign_host():
            return
        self._send(405, _error(405, f"method {self.command} not allowed: the explorer only reads (GET)"))

    do_POST = do_PUT = do_DELETE = do_PATCH = do_OPTIONS = _refuse


def check_host(host: str, allow_remote: bool) -> None:
    if host not in LOOPBACK and not allow_remote:
        raise UsageError(f"--host {host}: not a loopback address; the explorer serves the whole log to anyone "
                         "who can reach it, so pass --allow-remote to serve beyond this machine")


def make_server(con, host: str = "127.0.0.1", port: int = 8765, verbose: bool = False,
                allow_remote: bool = False, explorer: Explorer | None = None,
                handler_class: type = Handler) -> ThreadingHTTPServer:
    """A server bound to (host, port); port 0 picks a free one. UsageError when it cannot bind.
    It answers only requests addressed to its own origin (``host_allowed``). ``explorer``,
    ``handler_class``: the workbench's or the rating page's (explore/workbench.py)."""
    handler = type("BoundHandler", (handler_class,), {"explorer": explorer or Explorer(con), "quiet": not verbose,
                                                      "allow_remote": allow_remote, "host": host})
    try:
        httpd = ThreadingHTTPServer((host, port), handler)
    except OSError as exc:
        reason = "in use" if exc.errno in (98, 48) else (exc.strerror or str(exc))
        raise UsageError(f"--port {port} on {host}: cannot listen ({reason}); choose another --port "
                         "(0 picks a free one)") from None
    httpd.daemon_threads = True
    return httpd


def url_of(httpd: ThreadingHTTPServer) -> str:
    host, port = httpd.server_address[:2]
    shown = f"[{host}]" if ":" in host else host
    return f"http://{shown}:{port}/"


def serve(db: Path, host: str = "127.0.0.1", port: int = 8765, allow_remote: bool = False,
          verbose: bool = False, say=print) -> None:
    """Serve ``db`` until Ctrl-C (KeyboardInterrupt propagates: the command line exits 130)."""
    check_host(host, allow_remote)
    con = open_log(Path(db))
    try:
        httpd = make_server(con, host, port, verbose, allow_remote)
        try:
            n = con.execute("SELECT count(*) FROM trials").fetchall()[0][0]
            say(f"explore: {db} ({n} trials) at {url_of(httpd)}  (Ctrl-C stops)", flush=True)
            httpd.serve_forever(poll_interval=0.2)
        finally:
            httpd.server_close()
    finally:
        con.close()
