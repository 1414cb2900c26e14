"""The recurrent baseline (psl_repro/baselines/gru.py): the contract, its numpy prediction against
PyTorch's, deterministic training, the carried state, and a reduced run serial against 2 workers."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch", reason='PyTorch not installed (the neural extra: pip install -e ".[neural]")')

from psl_repro.baselines.gru import GRU, GRUParams  # noqa: E402
from psl_repro.learner import Learner, check_conformance  # noqa: E402
from tests.conftest import cli, copy_run  # noqa: E402

RNG = np.random.default_rng(3)
# 3-D events: (u_ang, u_lin, one sensor); two contexts
SEQ_A = np.column_stack([np.full(40, 0.1), np.linspace(0, 0.5, 40), np.linspace(4.0, 1.0, 40)])
SEQ_B = np.column_stack([np.full(30, -0.1), np.full(30, 0.3), np.linspace(1.0, 6.0, 30)])
SEQ_A2, SEQ_B2 = SEQ_A + 0.02, SEQ_B - 0.02


def small(max_epochs=4, **kw) -> GRU:
    g = GRU(GRUParams(widths=(0.15, 0.2, 1.6), hidden=8, max_epochs=max_epochs, chunk=10, **kw), ["A", "B"],
            random_state=0)
    g.fit([("A", SEQ_A), ("B", SEQ_B), ("A", SEQ_A2), ("B", SEQ_B2)], skip=2)
    return g


@pytest.fixture(scope="module")
def model() -> GRU:
    return small()


def test_keeps_the_learner_contract(model, tmp_path):
    assert isinstance(model, Learner) and model.place_estimate == "sensory"
    check_conformance(model, SEQ_A[:5], tmp_path)
    assert model.summary()["validation_demos"] in ([0, 1], [0, 3], [1, 2], [2, 3])  # one per context


def test_numpy_prediction_is_pytorchs_forward(model):
    """The numpy GRU step, run over a history, gives the network's output to float32 precision."""
    from psl_repro.baselines.gru import _Net

    W = model._weights
    net = _Net(torch, model.n_inputs, model.params.hidden, 3)
    net.load_state_dict({k: torch.tensor(v, dtype=torch.float32) for k, v in W.items() if k not in ("mean", "scale")})
    h = SEQ_A[:12].copy()
    h[0, :2] = np.nan
    lam = np.array([1.0, 0.1])
    x = torch.tensor(model._encode(h, np.tile(lam, (len(h), 1)))[None], dtype=torch.float32)
    want = net(x)[0][0, -1].detach().double().numpy() * model._w + W["mean"]
    want[2:] = np.clip(want[2:], 0, 16)
    got, per = model.predict_with_contexts(h, {"A": 1.0, "B": 0.1})
    np.testing.assert_allclose(got.event, want, rtol=1e-4, atol=1e-4)
    np.testing.assert_allclose(per["A"], got.event)  # context A's own λ is the goal signal here


def test_the_carried_state_is_the_state_read_from_the_start(model, tmp_path):
    """Step by step (the runner's calls) and each history on its own in a fresh model give the same."""
    from psl_repro.baselines.gru import GRU as G

    path = model.save(tmp_path / "m.npz")
    stepwise, fresh = G.load(path), None
    h = SEQ_B[:15].copy()
    h[0, :2] = np.nan
    for t in range(1, len(h) + 1):
        a, _ = stepwise.predict_with_contexts(h[:t], {"A": 0.1, "B": 1.0})
        fresh = G.load(path)
        b, _ = fresh.predict_with_contexts(h[:t], {"A": 0.1, "B": 1.0})
        np.testing.assert_allclose(a.event, b.event, rtol=0, atol=1e-12)
    again, _ = stepwise.predict_with_contexts(h, {"A": 0.1, "B": 1.0})  # the same question twice
    np.testing.assert_array_equal(again.event, a.event)
    other, _ = stepwise.predict_with_contexts(h[:4], {"A": 0.1, "B": 1.0})  # a new trial: read anew
    np.testing.assert_allclose(other.event, G.load(path).predict_with_contexts(h[:4], {"A": 0.1, "B": 1.0})[0].event,
                               atol=1e-12)


def test_training_is_deterministic_and_the_model_file_reproducible(model, tmp_path):
    a = model.save(tmp_path / "a.npz").read_bytes()
    b = small().save(tmp_path / "b.npz").read_bytes()
    assert a == b
    assert torch.get_num_threads() >= 1 and not torch.are_deterministic_algorithms_enabled()  # put back


def test_the_skip_leaves_the_first_targets_untaught(model):
    x, y, m = model._batch(torch, [(0, SEQ_A)], skip=5)
    assert x.shape == (2, 39, model.n_inputs)  # with and without commands
    assert m[:, :5].sum() == 0 and bool((m[:, 5:] == 1).all())
    assert bool((x[1, :, :2] == 0).all()) and bool((x[1, :, 3] == 1).all())  # no command: zero, flagged
    assert bool((x[0, 0, 3] == 1)) and bool((x[0, 1:, 3] == 0).all())  # e_1 = (∅, y_1)


def test_bad_parameters_are_refused():
    with pytest.raises(ValueError, match="hidden"):
        GRUParams(widths=(1.0, 1.0, 1.0), hidden=0)
    with pytest.raises(ValueError, match="widths"):
        GRUParams(widths=(1.0,))
    with pytest.raises(ValueError, match="context"):
        GRU(GRUParams(widths=(1.0, 1.0, 1.0)), ["A"]).fit([("Z", SEQ_A)])


@pytest.fixture(scope="module")
def gru_runs(tmp_path_factory, prepared):
    """A reduced gru run (quick profile, 2 epochs, 60 steps) with 1 and with 2 workers."""
    fields = dict(profile="quick", learner="gru", epochs=2, settings={"max_steps": 60})
    src = prepared(**fields)
    out = {}
    for w in (1, 2):
        d = copy_run(src, tmp_path_factory.mktemp(f"gru{w}") / "run")
        cli("run-all", "--profile", "quick", "--learner", "gru", "--epochs", "2", "--max-steps", "60",
            "--workers", str(w), "--out", d, *(["--no-report"] if w == 1 else []))
        out[w] = d
    return out


def test_serial_and_two_workers_log_the_same(gru_runs):
    d = [cli("digest", "--db", gru_runs[w] / "log.duckdb").stdout for w in (1, 2)]
    assert d[0] == d[1] and "trial_events" in d[0]


def test_a_gru_run_logs_sensory_places_and_reports_the_comparison(gru_runs):
    import duckdb

    con = duckdb.connect(str(gru_runs[2] / "log.duckdb"), read_only=True)
    try:
        s = con.execute("SELECT summary_json FROM models").fetchone()[0]
        n, placed, src = con.execute("SELECT count(*), count(place_x), count(source_demo_id) FROM trial_events").fetchone()
    finally:
        con.close()
    assert '"place_estimate": "sensory"' in s
    assert placed > 0.9 * n and src == 0  # a place for each predicted percept, no recorded source
    report = (gru_runs[2] / "report.md").read_text()
    assert "## Covert reenactment" in report and "coherent" in report


def test_trial_reruns_a_logged_gru_trial_exactly(gru_runs, tmp_path):
    """The carried state starts anew with each trial: the last covert trial of the serial run (after
    the others in the same model object) reruns alone (``trial``) to the same steps and places."""
    import duckdb

    db = gru_runs[1] / "log.duckdb"
    q = "SELECT u_lin, place_x FROM trial_events WHERE trial_id = {} ORDER BY step"
    con = duckdb.connect(str(db), read_only=True)
    try:
        tid, cond, seed = con.execute("SELECT trial_id, condition, seed FROM trials WHERE mode = 'covert' "
                                      "ORDER BY trial_id DESC LIMIT 1").fetchone()
        logged = con.execute(q.format(tid)).df()
    finally:
        con.close()
    cli("trial", "--db", db, "--condition", cond, "--mode", "covert", "--seed", str(seed), "--out", tmp_path / "one")
    con = duckdb.connect(str(tmp_path / "one" / "log.duckdb"), read_only=True)
    try:
        again = con.execute(q.format(0)).df()
    finally:
        con.close()
    np.testing.assert_array_equal(again["u_lin"].to_numpy(), logged["u_lin"].to_numpy())
    np.testing.assert_array_equal(again["place_x"].to_numpy(), logged["place_x"].to_numpy())


def test_the_comparison_figure_draws_a_panel_per_log(gru_runs, tmp_path):
    from paper_figures import cmp_learner_covert_paths as F

    db = gru_runs[1] / "log.duckdb"
    assert F.draw([db, db], tmp_path, "bed-kitchen").is_file()
    assert F.main(["--db", str(db), "--condition", "nowhere", "--out", str(tmp_path)]) == 2
