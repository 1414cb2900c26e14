"""One definition of the control step and of the outcome words (issue 32, item 4): outside the
tests, the literal 0.05 (the step, s) and each word of :class:`psl_repro.outcomes.Outcome` appear
once, in psl_repro/outcomes.py. Everything else reads ``Outcome``, ``STEP_SECONDS`` (or
``kinematics.DT``) or, over a log, the step its ``meta`` records.

What is scanned: every Python file of psl_repro/, analysis/ and paper_figures/, parsed
(``ast``: comments are never read, and the expressions inside f-strings are), with its
docstrings skipped (documentation, like comments). A number equal to 0.05 (0.05, .05, 5e-2,
...) is a hit. A string is a hit when it is an outcome word (``"failed"``, ``f"{r['correct']}"``)
or holds one in quotes (the SQL ``WHERE outcome = 'correct'``), and when it writes the step as
text (``"0.05 s"``). The SQL files are read without their ``--`` comments, for quoted words and
the number.

A 0.05 that means something else (metres, a significance level, ...) is listed in
``OTHER_005`` with its meaning, line by line; a new 0.05 anywhere fails until it is read and
listed or replaced.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from psl_repro.outcomes import STEP_SECONDS, Outcome

ROOT = Path(__file__).resolve().parents[1]
HOME = "psl_repro/outcomes.py"
WORDS = tuple(o.value for o in Outcome)

#: Every 0.05 that is not the control step: (file, the stripped source line) -> its meaning.
OTHER_005 = {
    ("psl_repro/benches/psl.py", "ev = demos[1][1] + np.random.default_rng(seed + 2).normal(0, 0.05, demos[1][1].shape)"):
        "noise sd of the benchmark's query events",
    ("psl_repro/benches/laser.py", "pts = np.vstack([resample_path(b.route, 0.05)[0] for b in plan.behaviors])"):
        "m, route resampling step",
    ("psl_repro/config.py", "RECOGNITION_SIGMAS = (0.025, 0.05, 0.1, 0.2, 0.4)"): "recognition σ grid",
    ("psl_repro/world/geometry.py", "def resample_path(points: np.ndarray, step: float = 0.05) -> tuple[np.ndarray, np.ndarray]:"):
        "m, route resampling step",
    ("psl_repro/world/geometry.py", "max_heading: float = np.deg2rad(30.0), step: float = 0.05) -> float:"):
        "m, route resampling step",
    ("psl_repro/world/floorplan.py", "ROUTE_CLEARANCE = ROBOT_RADIUS + 0.05"): "m, clearance margin",
    ("psl_repro/world/floorplan.py", "pts, _ = geo.resample_path(leg.reshape(2, 2), 0.05)"): "m, route resampling step",
    ("psl_repro/demos/teleop.py", "_DS = 0.05  # m, route resampling step"): "m, route resampling step",
    ("psl_repro/demos/teleop.py", "v_brake = math.sqrt(2 * 0.45 * max(d_goal - 0.5 * st.stop_radius, 0.0)) + 0.05"):
        "m/s, creep speed while braking",
    ("psl_repro/demos/record.py", "pts, heading = geo.resample_path(np.asarray(b.route, float), 0.05)"):
        "m, route resampling step",
    ("psl_repro/demos/record.py", "idx = [i for i in range(len(pts)) if 1.0 <= s[i] <= s[-1] - 1.0][:: max(1, int(round(step / 0.05)))]"):
        "m, the resampling step just above",
    ("psl_repro/trials/perturb.py", "AREA_CLEARANCE = ROBOT_RADIUS + 0.05"): "m, clearance margin",
    ("psl_repro/explore/browser.py", "def wait_for(driver, script: str, timeout: float = 60.0, poll: float = 0.05):"):
        "s, browser polling interval",
    ("psl_repro/sweep/differ.py", "ALPHA = 0.05"): "significance level",
    ("analysis/verdicts.py", "SHARE_MARGINS = (0.05, 0.10, 0.15)"): "share margins",
    ("analysis/verdicts.py", "ALPHA = 0.05"): "significance level",
    ("paper_figures/fig04_environment.py", "LEFT, RIGHT, TOP, XLABEL = 0.59, 0.05, 0.46, 0.55"): "in, figure margin",
    ("analysis/metrics.py", "def tost(a, b=None, margin_sd: float = 0.5, alpha: float = 0.05) -> dict:"):
        "significance level",
}
#: Outcome words that are another vocabulary's: (file, stripped line) -> what they are.
OTHER_WORDS = {
    ("psl_repro/sweep/run.py", 'return {"status": "failed", "error": msg, "wall_seconds": time.perf_counter() - t0, "n_trials": None}'):
        "a sweep point's status",
    ("psl_repro/sweep/run.py", 'res = {"status": "failed", "error": f"{type(exc).__name__}: {exc}".splitlines()[0],'):
        "a sweep point's status",
    ("psl_repro/envs/apartment.py", '"context": self._context, "reached": tw.goal, "goal_step": tw.goal_step, "collided": bool(collided),'):
        "a key of the Gymnasium env's info (the goal reached)",
}

QUOTED = re.compile(r"""(['"])(%s)\1""" % "|".join(WORDS))
STEP_TEXT = re.compile(r"(?<![\w.])0?\.050*\s*s\b")
NUMBER_005 = re.compile(r"(?<![\w.])0?\.050*(?![\w.])")


def _docstrings(tree: ast.AST) -> set[int]:
    """ids of the docstring nodes (module, class, function)."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
                    and isinstance(body[0].value.value, str):
                out.add(id(body[0].value))
    return out


def python_hits(source: str) -> list[tuple[int, str, str]]:
    """(line, what, the stripped source line) of each step literal or outcome word, in line order."""
    lines = source.splitlines()
    tree = ast.parse(source)
    docs = _docstrings(tree)
    hits = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Constant) or id(node) in docs:
            continue
        v, n = node.value, node.lineno
        if isinstance(v, (int, float)) and not isinstance(v, bool) and v == STEP_SECONDS:
            hits.append((n, "0.05", lines[n - 1].strip()))
        elif isinstance(v, str):
            words = [v] if v in WORDS else [m.group(2) for m in QUOTED.finditer(v)]
            hits += [(n, w, lines[n - 1].strip()) for w in words]
            if STEP_TEXT.search(v):
                hits.append((n, "0.05 s", lines[n - 1].strip()))
    return sorted(hits)


def sql_hits(source: str) -> list[tuple[int, str, str]]:
    hits = []
    for i, raw in enumerate(source.splitlines(), 1):
        text = raw.split("--")[0]
        hits += [(i, m.group(2), raw.strip()) for m in QUOTED.finditer(text)]
        hits += [(i, "0.05", raw.strip()) for _ in NUMBER_005.finditer(text)]
    return hits


def _files():
    for top in ("psl_repro", "analysis", "paper_figures"):
        for f in sorted((ROOT / top).rglob("*")):
            rel = f.relative_to(ROOT).as_posix()
            if f.suffix in (".py", ".sql") and "__pycache__" not in rel:
                yield rel, f


def _all_hits() -> dict[str, list[tuple[int, str, str]]]:
    out = {}
    for rel, f in _files():
        text = f.read_text(encoding="utf-8")
        out[rel] = python_hits(text) if f.suffix == ".py" else sql_hits(text)
    return out


HITS = _all_hits()


def test_the_scan_reads_the_tree():
    """Not trivially empty: the scanned files include the analysis, its SQL and the figures."""
    names = set(HITS)
    assert HOME in names and "analysis/goal_rates.sql" in names and "paper_figures/fig09_execution_times.py" in names
    assert len(names) > 100


def test_the_words_and_the_step_are_written_once_in_outcomes():
    got = sorted(w for _, w, _ in HITS[HOME])
    assert got == sorted(WORDS + ("0.05",)), got


def test_no_step_literal_outside_outcomes():
    found = [f"{rel}:{n}: {line}" for rel, hits in HITS.items() if rel != HOME for n, w, line in hits
             if w.startswith("0.05") and (w != "0.05" or (rel, line) not in OTHER_005)]
    assert not found, ("the control step written as a literal (use STEP_SECONDS, kinematics.DT or the log's "
                       "eventlog.step_seconds; a 0.05 with another meaning goes into OTHER_005):\n" + "\n".join(found))


def test_no_outcome_word_outside_outcomes():
    found = [f"{rel}:{n}: {w!r} in {line}" for rel, hits in HITS.items() if rel != HOME for n, w, line in hits
             if w in WORDS and (rel, line) not in OTHER_WORDS]
    assert not found, "an outcome word written as a literal (use Outcome):\n" + "\n".join(found)


def test_every_exception_is_still_there():
    """A listed line that no longer holds its literal is stale: drop it from the list."""
    seen = {(rel, line) for rel, hits in HITS.items() for _, _, line in hits}
    stale = sorted(set(OTHER_005) - seen) + sorted(set(OTHER_WORDS) - seen)
    assert not stale, stale


@pytest.mark.parametrize("source, expected", [
    ('x = n * 0.05\n', ["0.05"]),
    ('x = n * .05 + 5e-2\n', ["0.05", "0.05"]),
    ('ok = row["outcome"] == "failed"\n', ["failed"]),
    ("t = f\"{r['correct']:.0%}\"\n", ["correct"]),
    ('q = "SELECT 1 FROM trials WHERE outcome = \'wrong_goal\'"\n', ["wrong_goal"]),
    ('h = "step limit (steps of 0.05 s)"\n', ["0.05 s"]),
    ('h = f"{k * 0.05:.0f} s, {-0.05}"\n', ["0.05", "0.05"]),
    ("h = f\"{', '.join(t[['behavior', 'correct']])}\"\n", ["correct"]),
    ('def f():\n    """Returns \'reached\' or 0.05 s."""\n    return 1  # "correct" 0.05\n', []),
    ('x = "correctly"; y = "reached a goal"; z = 0.5; w = 0.055\n', []),
])
def test_the_scanner_finds_what_it_should(source, expected):
    assert [w for _, w, _ in python_hits(source)] == expected


def test_the_sql_scanner():
    sql = "-- 'correct' in a comment, 0.05\nSELECT avg(CASE WHEN outcome = 'failed' THEN 1 END), n * 0.05 FROM t\n"
    assert [w for _, w, _ in sql_hits(sql)] == ["failed", "0.05"]
