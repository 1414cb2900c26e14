"""Novel routes (docs/recognition.md): the routes file and the map's [routes.<name>], the
teleoperator's drive along one, its seed, and recognize's novel_teleop streams."""

from __future__ import annotations

import duckdb
import numpy as np
import pytest

from psl_repro import seeding
from psl_repro.demos.record import drive_route
from psl_repro.errors import MapError
from psl_repro.world.floorplan import Route, default_routes, load_map_from_source, load_routes, load_routes_from_source
from tests.conftest import cli
from tests.world_helpers import GOOD

#: the default apartment's map_id before novel routes existed: every logged run_id holds it
DEFAULT_MAP_ID = "710948c8dc03"
ONE = '[routes.bathroom-kitchen]\nstart = "bathroom"\ngoal = "kitchen"\n' \
      'route = [[-1.9, 3.3], [-1.9, 2.1], [-1.2, 1.5], [3.5, 1.5], [4.6, 1.45]]\n'


def test_the_default_apartment_is_unchanged_and_its_six_routes_load(default_plan):
    assert default_plan.map_id == DEFAULT_MAP_ID and default_plan.routes == ()
    routes = default_routes(default_plan)
    assert all(isinstance(r, Route) for r in routes)
    got = {r.name: (r.start, r.goal, r.context) for r in routes}
    assert got == {"storage-tv": ("storage", "tv", "ToTV"), "storage-elevator": ("storage", "elevator", "GoOut"),
                   "bed-kitchen": ("bed", "kitchen", "ToKitchen"), "bed-elevator": ("bed", "elevator", "GoOut"),
                   "bathroom-kitchen": ("bathroom", "kitchen", "ToKitchen"), "bathroom-tv": ("bathroom", "tv", "ToTV")}
    demonstrated = {(b.start, b.goal) for b in default_plan.behaviors}
    assert not demonstrated & {(r.start, r.goal) for r in routes}  # never demonstrated
    for r in routes:  # start and goal centres added, as for behaviours
        assert r.route[0].tolist() == list(default_plan.area_pose(r.start)[:2])
        assert r.route[-1].tolist() == list(default_plan.area_pose(r.goal)[:2])
    other = load_map_from_source(GOOD, "flat.toml")
    assert default_routes(other) == ()  # another map gets none by default


BAD = [
    # (routes file text, expected message part)
    (ONE.replace('start = "bathroom"', 'start = "bathrm"'),
     "routes.toml: routes.bathroom-kitchen.start: unknown area 'bathrm' (known: "),
    (ONE.replace("[3.5, 1.5]", "[3.5, 3.0]"), "routes.toml: routes.bathroom-kitchen.route: leg (-1.2, 1.5) -> (3.5, 3) "
                                              "crosses a wall"),
    (ONE.replace("[-1.2, 1.5]", "[-1.2, 0.9]"), "routes need 0.35 m"),
    (ONE.replace('goal = "kitchen"', 'goal = "bathroom"'), "routes.bathroom-kitchen.goal: is the same area as the start"),
    (ONE.replace('goal = "kitchen"', 'goal = "bed"'),
     "routes.bathroom-kitchen.goal: no behavior ends at area 'bed', so the route has no true context"),
    (ONE.replace("[routes.bathroom-kitchen]", "[routes.GoOut]"), "routes.toml: routes.GoOut: 'GoOut' is already the name "
                                                                 "of a behavior"),
    (ONE.replace('start = "bathroom"', 'start = "bathroom"\ncontext = "ToTV"'),
     "routes.bathroom-kitchen.context: unknown key"),
    (ONE + "\n[[walls]]\npoints = [[0, 0], [1, 0]]\n", "routes.toml: walls: unknown key"),
    ("description = 'none'\n", "routes.toml: routes: missing"),
    ("[routes]\n", "routes.toml: routes: needs at least one route"),
    (ONE.replace('[routes.bathroom-kitchen]', '[routes.bathroom-kitchen'), "routes.toml: not valid TOML"),
]


@pytest.mark.parametrize("text, message", BAD, ids=[b[1][:40] for b in BAD])
def test_each_bad_routes_file_is_one_line(default_plan, text, message):
    with pytest.raises(MapError) as exc:
        load_routes_from_source(text, default_plan, "routes.toml")
    assert message in str(exc.value) and "\n" not in str(exc.value)


def test_routes_files_on_disk(default_plan, tmp_path):
    f = tmp_path / "mine.toml"
    f.write_text(ONE)
    (r,) = load_routes(f, default_plan)
    assert (r.name, r.context) == ("bathroom-kitchen", "ToKitchen")
    with pytest.raises(MapError, match="nope.toml: no such routes file"):
        load_routes(tmp_path / "nope.toml", default_plan)


def test_a_map_names_routes_and_a_file_may_not_repeat_them():
    text = GOOD.replace("[behaviors.ToTV]", '[areas.sofa]\nx = 7.0\ny = 1.5\n\n[behaviors.ToTV]')
    plan = load_map_from_source(text + '\n[routes.FromSofa]\nstart = "sofa"\ngoal = "tv"\n', "flat.toml")
    (r,) = plan.routes
    assert (r.name, r.start, r.goal, r.context) == ("FromSofa", "sofa", "tv", "ToTV")
    with pytest.raises(MapError, match="routes.FromSofa: the map already names a route 'FromSofa'"):
        load_routes_from_source('[routes.FromSofa]\nstart = "sofa"\ngoal = "tv"\n', plan)
    with pytest.raises(MapError, match="flat.toml: routes.Back.goal: no behavior ends at area 'bed'"):
        load_map_from_source(text + '\n[routes.Back]\nstart = "tv"\ngoal = "bed"\n', "flat.toml")


# ------------------------------------------------------------------ driving one
@pytest.fixture(scope="module")
def bathroom_kitchen(default_plan):
    (r,) = load_routes_from_source(ONE, default_plan)
    return r


def test_a_novel_route_is_driven_to_its_goal_and_its_seed_is_its_own(default_plan, bathroom_kitchen):
    d, problems = drive_route(default_plan, bathroom_kitchen, 0)
    assert problems == [] and d.verified and d.collisions == 0
    gx, gy, gr = default_plan.goal_circle("kitchen")
    assert np.hypot(d.x[-1] - gx, d.y[-1] - gy) <= gr
    assert (d.behavior, d.context, d.origin, d.seed) == ("bathroom-kitchen", "ToKitchen", "novel_teleop",
                                                          seeding.novel_drive_seed(0, "bathroom-kitchen"))
    again, _ = drive_route(default_plan, bathroom_kitchen, 0)
    assert again.events.tobytes() == d.events.tobytes()  # same seed: identical events
    other, _ = drive_route(default_plan, bathroom_kitchen, 1)
    assert other.events.shape != d.events.shape or not np.array_equal(other.events, d.events)


def test_a_drive_that_misses_its_goal_is_left_out_in_one_line(default_plan, bathroom_kitchen, monkeypatch):
    from psl_repro.demos import record
    from psl_repro.recognition import teleop_streams

    real = record.drive_route
    fails = Route(name="bathroom-tv", context="ToTV", start="bathroom", goal="tv", route=bathroom_kitchen.route)

    def drive(plan, route, seed):  # the real verification problems of a drive that ended in the kitchen
        d, _ = real(plan, bathroom_kitchen, seed)
        cols = {"x": d.x, "y": d.y, "t": d.t}
        return d, record.verify(plan, route, cols, durations=None) if route is fails else []

    monkeypatch.setattr(record, "drive_route", drive)
    said = []
    streams = teleop_streams(default_plan, [bathroom_kitchen, fails], 0, 10, said.append)
    assert [(s.stream_id, s.kind, s.truth, s.condition) for s in streams] == [
        (10, "novel_teleop", "ToKitchen", "bathroom-kitchen")]
    assert len(said) == 1 and said[0].startswith("recognize: novel route bathroom-tv (bathroom -> tv, seed ")
    assert "left out: ended at (" in said[0] and "outside the 'tv' circle" in said[0]


# ------------------------------------------------------------------ recognize
@pytest.fixture()
def demos_log(default_plan, default_demos, tmp_path):
    """A log holding two demonstrations per behaviour and the default apartment, nothing else."""
    from psl_repro import eventlog
    from psl_repro.demos.record import write_demos

    db = tmp_path / "log.duckdb"
    con = eventlog.open_log(db)
    try:
        write_demos(con, default_plan, [d for d in default_demos if d.demo_id % 4 in (1, 2)])
    finally:
        con.close()
    return db


def _kinds(db):
    con = duckdb.connect(str(db), read_only=True)
    try:
        return (dict(con.execute("SELECT kind, count(*) FROM recognition_streams GROUP BY kind").fetchall()),
                con.execute("SELECT condition, truth, n_steps FROM recognition_streams WHERE kind = 'novel_teleop' "
                            "ORDER BY stream_id").fetchall(),
                con.execute("SELECT n_holdout, n_novel FROM recognitions").fetchall())
    finally:
        con.close()


def test_recognize_drives_the_default_apartments_novel_routes(demos_log):
    r = cli("recognize", "--db", demos_log, "--learner", "knn", "--sigma", "0.1", "--workers", "1")
    assert "6 held-out demonstrations (knn, k = 1), 6 drives along novel routes" in r.stdout
    assert "novel_teleop σ = 0.1: final " in r.stdout and "    route storage-tv (truth ToTV" in r.stdout
    kinds, teleop, runs = _kinds(demos_log)
    assert kinds == {"holdout": 6, "novel_teleop": 6} and runs == [(6, 6)]
    assert [t[:2] for t in teleop] == [("storage-tv", "ToTV"), ("storage-elevator", "GoOut"),
                                       ("bed-kitchen", "ToKitchen"), ("bed-elevator", "GoOut"),
                                       ("bathroom-kitchen", "ToKitchen"), ("bathroom-tv", "ToTV")]
    # the report's recognition section summarises them beside novel_overt, one row per route
    from analysis import recognition as AR
    from psl_repro import report

    con = duckdb.connect(str(demos_log), read_only=True)
    try:
        runs = AR.latest(con)
        rec = (runs, AR.streams(con, runs["recognition_id"]))
    finally:
        con.close()
    md = report.build(report.ReportInputs(recognition=rec),
                      sections=[report.sections.section_recognition]).markdown(demos_log.parent)
    assert "The teleoperator's drives along the novel routes (6 drives" in md
    assert "| route | truth | duration (s) | final guess | final right | steps right |" in md
    assert "| storage-tv | ToTV |" in md


@pytest.mark.slow
def test_recognize_takes_a_routes_file_and_no_novel_turns_them_off(demos_log, tmp_path):
    f = tmp_path / "one.toml"
    f.write_text(ONE)
    cli("recognize", "--db", demos_log, "--learner", "knn", "--sigma", "0.1", "--routes", f)
    kinds, teleop, _ = _kinds(demos_log)
    assert kinds == {"holdout": 6, "novel_teleop": 1} and [t[:2] for t in teleop] == [("bathroom-kitchen", "ToKitchen")]
    r = cli("recognize", "--db", demos_log, "--learner", "knn", "--sigma", "0.1", "--no-novel")
    assert "novel" not in r.stdout
    assert _kinds(demos_log)[0] == {"holdout": 12, "novel_teleop": 1}


@pytest.mark.parametrize("edit, words", [(lambda f: f.write_text(ONE.replace('"bathroom"', '"bathrm"')),
                                          "unknown area 'bathrm'"),
                                         (lambda f: None, "no such routes file")])
def test_a_bad_routes_file_is_one_line_and_writes_nothing(demos_log, tmp_path, edit, words):
    f = tmp_path / "routes.toml"
    edit(f)
    before = demos_log.read_bytes()
    r = cli("recognize", "--db", demos_log, "--learner", "knn", "--routes", f, check=False)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and words in r.stderr
    assert demos_log.read_bytes() == before
    r = cli("recognize", "--db", demos_log, "--learner", "knn", "--routes", f, "--no-novel", check=False)
    assert r.returncode == 2 and "--no-novel" in r.stderr and demos_log.read_bytes() == before
