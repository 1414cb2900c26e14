"""The compiled kernels give what the numpy code gives, to the last bit (psl_repro/kernels;
docs/performance.md): matching, training, the powers and draws, the laser, and whole trials."""

from __future__ import annotations

import numpy as np
import pytest

from psl_repro import kernels
from psl_repro.errors import UsageError
from psl_repro.psl import PSL, PSLParams
from psl_repro.trials import _compiled as goal_kernels

pytest.importorskip("numba", reason="numba is not installed")


def _with_backend(obj, name: str):
    from psl_repro.baselines import _compiled as knn_kernels
    from psl_repro.psl import _compiled as psl_kernels

    obj._kernels = (psl_kernels if isinstance(obj, PSL) else knn_kernels).load(name)
    return obj


def _sequences(rng, n_seq=4, D=3):
    """One random walk, shifted and repeated with a little noise: the sequences revisit each
    other's stretches, so hypotheses grow long and branch."""
    pattern = np.cumsum(rng.normal(0.0, 0.6, (20, D)), axis=0)
    out = []
    for i in range(n_seq):
        walk = np.concatenate([np.roll(pattern, 5 * i, axis=0)] * 3)
        out.append((("A", "B")[i % 2], np.round(walk + rng.normal(0.0, 0.05, walk.shape), 1)))
    return out


def _train(name: str, seed: int, skip: int = 0, confidence: str = "linear"):
    rng = np.random.default_rng(seed)
    demos = _sequences(rng)
    params = PSLParams.text(widths=(1.0, 0.8, 1.2), train_skip=skip, confidence=confidence)
    psl = _with_backend(PSL(params, ["A", "B"], random_state=seed + 1), name)
    psl.fit(demos, epochs=3)
    return psl, demos


@pytest.mark.parametrize("seed,confidence,skip", [(0, "linear", 0), (1, "squared", 0), (2, "linear", 3)])
def test_training_builds_the_same_library_with_either_backend(seed, confidence, skip):
    a, _ = _train("numba", seed, skip, confidence)
    b, _ = _train("numpy", seed, skip, confidence)
    assert len(a) > 200 and a.history_length > 3  # a forest with depth, not a trivial one
    for key, arr in a._arrays().items():
        np.testing.assert_array_equal(arr, b._arrays()[key], err_msg=key)


def _same_prediction(p, q) -> bool:
    same_event = (p.event is None and q.event is None) or (
        p.event is not None and q.event is not None and np.array_equal(p.event, q.event))
    return same_event and (p.n_matching, p.hypothesis_id, p.length, p.alpha, p.power, p.source) == (
        q.n_matching, q.hypothesis_id, q.length, q.alpha, q.power, q.source)


def _assert_the_same_predictions(psl, h, lam, ra, rb) -> None:
    """predict_with_contexts on both backends: the same prediction and per-context targets,
    each drawing from its own generator (``ra``, ``rb``, seeded alike)."""
    pa, ca = _with_backend(psl, "numba").predict_with_contexts(h, lam, ra)
    pb, cb = _with_backend(psl, "numpy").predict_with_contexts(h, lam, rb)
    assert _same_prediction(pa, pb)
    for c in ca:
        assert (ca[c] is None) == (cb[c] is None)
        if ca[c] is not None:
            np.testing.assert_array_equal(ca[c], cb[c])


@pytest.mark.parametrize("seed", [0, 3])
def test_matching_and_predictions_agree_with_nan_dimensions_and_lambda(seed):
    psl, demos = _train("numba", seed)
    rng = np.random.default_rng(seed + 7)
    ra, rb = np.random.default_rng(11), np.random.default_rng(11)
    lam = {"A": 1.0, "B": 0.1}
    checked = 0
    for _ctx, ev in demos:
        for t in range(1, ev.shape[0], 3):
            h = ev[max(0, t - 6) : t + 1] + rng.normal(0.0, 0.3, (min(t, 6) + 1, 3))
            if t % 2:
                h[:, 0] = np.nan  # a dimension missing in every event (the laser-only history)
            if t % 5 == 0:
                h[-1, 1] = np.nan  # and one missing in the newest event only
            ma = _with_backend(psl, "numba")._match(h)
            mb = _with_backend(psl, "numpy")._match(h)
            np.testing.assert_array_equal(ma.ids, mb.ids)
            np.testing.assert_array_equal(ma.alpha, mb.alpha)
            np.testing.assert_array_equal(ma.length, mb.length)
            oa, ob = np.argsort(ma.root_ids), np.argsort(mb.root_ids)  # roots: in no particular order
            np.testing.assert_array_equal(ma.root_ids[oa], mb.root_ids[ob])
            np.testing.assert_array_equal(ma.root_alpha[oa], mb.root_alpha[ob])
            _assert_the_same_predictions(psl, h, lam, ra, rb)
            checked += ma.n_matching > 0
    assert checked > 20
    assert ra.random() == rb.random()  # the same number of draws


def test_matching_agrees_when_stored_events_have_nan():
    """A library taught events with a missing dimension keeps NaN in its stored events: the
    compiled walk then tests every dimension for NaN (``rows_nan``), and still gives the
    numpy path's matches and predictions."""
    rng = np.random.default_rng(5)
    demos = _sequences(rng)
    params = PSLParams.text(widths=(1.0, 0.8, 1.2), train_skip=0)
    psl = _with_backend(PSL(params, ["A", "B"], random_state=6), "numba")
    psl.fit(demos, epochs=2)
    for ctx, ev in demos:  # fit refuses NaN; teach takes histories with a dimension missing
        for t in range(2, ev.shape[0], 4):
            h = ev[max(0, t - 4) : t].copy()
            h[:, 0] = np.nan
            psl.teach(h, ev[t], ctx, rng)
    psl.freeze()
    assert psl._frozen.rows_nan
    ra, rb = np.random.default_rng(12), np.random.default_rng(12)
    checked = 0
    for _ctx, ev in demos:
        for t in range(1, ev.shape[0], 2):
            h = ev[max(0, t - 6) : t + 1] + rng.normal(0.0, 0.2, (min(t, 6) + 1, 3))
            ma = _with_backend(psl, "numba")._match(h)
            mb = _with_backend(psl, "numpy")._match(h)
            np.testing.assert_array_equal(ma.ids, mb.ids)
            np.testing.assert_array_equal(ma.alpha, mb.alpha)
            _assert_the_same_predictions(psl, h, {"A": 1.0, "B": 0.2}, ra, rb)
            checked += ma.n_matching > 0
    assert checked > 20
    assert ra.random() == rb.random()


def test_the_laser_reads_the_same_ranges_and_sectors(default_plan):
    from psl_repro.world import _compiled
    from psl_repro.world.laser import Laser

    a = Laser.for_plan(default_plan, kernels=_compiled.load("numpy"))
    b = Laser.for_plan(default_plan, kernels=_compiled.load("numba"))
    rng = np.random.default_rng(4)
    x0, y0, x1, y1 = default_plan.bounds
    poses = 0
    while poses < 400:
        p = (rng.uniform(x0, x1), rng.uniform(y0, y1), rng.uniform(-7.0, 7.0))
        if default_plan.inside_furniture(np.array([p[:2]]))[0]:
            continue  # the one-sided cast needs the origin outside furniture
        np.testing.assert_array_equal(a.ranges(p), b.ranges(p))
        ra, sa = a.scan(p, np.random.default_rng(poses))  # the noise, its clipping and the sector sums
        rb, sb = b.scan(p, np.random.default_rng(poses))
        np.testing.assert_array_equal(ra, rb)
        np.testing.assert_array_equal(sa, sb)
        poses += 1


def _assert_same_trials(these, those) -> None:
    """Trial results equal row for row and column for column (wall clock aside)."""
    for a, b in zip(these, those, strict=True):
        assert {k: v for k, v in a.row.items() if k != "wall_seconds"} == {
            k: v for k, v in b.row.items() if k != "wall_seconds"}
        for part in ("events", "signals"):
            for col, va in getattr(a, part).items():
                vb = getattr(b, part)[col]
                if np.ma.isMaskedArray(va):
                    np.testing.assert_array_equal(np.ma.getmaskarray(va), np.ma.getmaskarray(vb), err_msg=col)
                    va, vb = va.filled(-1), vb.filled(-1)
                np.testing.assert_array_equal(va, vb, err_msg=col)


@pytest.mark.parametrize("learner", ["psl", "knn"])
def test_whole_trials_log_the_same_columns(learner, default_plan, default_demos, monkeypatch):
    from psl_repro.events import default_widths
    from psl_repro.experiment import demo_classifier, demo_places
    from psl_repro.learners import fit_knn, train_model
    from psl_repro.trials.conditions import Profile, trial_list
    from psl_repro.trials.runner import TrialContext, TrialSettings, run_trial

    specs = trial_list(default_plan, Profile("k", 1, repetitions=1), 0)
    chosen = [s for s in specs if s.mode == "overt"][:2] + [s for s in specs if s.mode == "covert"][:2]
    logs = {}
    for name in ("numba", "numpy"):
        monkeypatch.setenv(kernels.ENV, name)
        model = (train_model(default_demos, 1, 0) if learner == "psl"
                 else fit_knn(default_demos, default_widths(), skip=20))[0]
        assert kernels.active() == name and (model._kernels is None) == (name == "numpy")
        ctx = TrialContext(default_plan, model, demo_classifier(default_demos, default_plan),
                           TrialSettings(max_steps=120), "r", "m", demo_places(default_demos))
        logs[name] = [run_trial(s, ctx) for s in chosen]
    _assert_same_trials(logs["numba"], logs["numpy"])



def test_the_knn_baselines_nearest_keys_are_the_trees(default_demos):
    """The compiled nearest-key search gives what cKDTree gives, context by context, with
    missing dimensions and with keys at equal distances (quantised values make ties; a tie
    goes to the tree)."""
    from psl_repro.baselines.knn import KNN, KNNParams

    rng = np.random.default_rng(4)
    D = 6
    demos = [(c, np.round(rng.uniform(0, 3, (int(rng.integers(20, 60)), D)), 0))  # integers: many ties
             for c in ("a", "b", "a", "c")]
    fits = {}
    for name in ("numba", "numpy"):
        knn = _with_backend(KNN(KNNParams(widths=(1.0,) * D, radius=1.5), ("a", "b", "c")), name)
        knn.fit(demos)
        fits[name] = knn
    ties = 0
    for _ in range(300):
        e = np.round(rng.uniform(-0.5, 3.5, D), 1)
        e[rng.random(D) < 0.2] = np.nan
        if not np.isfinite(e).any():
            continue
        for (da, ja), (db, jb) in zip(fits["numba"]._nearest(e), fits["numpy"]._nearest(e)):
            np.testing.assert_array_equal(da, db)
            np.testing.assert_array_equal(ja, jb)
        mask = np.isfinite(e)
        pts, offsets, _ = fits["numba"]._block(mask)
        got = fits["numba"]._kernels.nearest_by_context(pts, offsets, e[mask])
        brute = np.abs(pts - e[mask]).max(axis=1)  # every row's distance
        for c in range(3):
            d = brute[offsets[c]:offsets[c + 1]]
            assert got[0][c] == d.min() and got[2][c] == (d == d.min()).sum()  # the count is exact
        ties += int((got[2] > 1).sum())
    assert ties > 50  # the tie rule was exercised


def test_the_backend_is_chosen_by_the_environment(monkeypatch):
    from psl_repro.psl import _compiled

    monkeypatch.setenv(kernels.ENV, "numpy")
    assert kernels.active() == "numpy" and _compiled.load() is None
    assert PSL(PSLParams(widths=(1.0,)), ["A"])._kernels is None
    monkeypatch.setenv(kernels.ENV, "numba")
    assert kernels.active() == "numba"
    monkeypatch.delenv(kernels.ENV)
    assert kernels.active() == "numba"  # the default when numba imports
    monkeypatch.setenv(kernels.ENV, "fortran")
    with pytest.raises(UsageError, match="'fortran'"):
        _compiled.load()
    with pytest.raises(UsageError, match="'cuda'"):
        kernels.load(_compiled, "cuda")


def test_asking_for_numba_without_numba_is_one_clear_error(monkeypatch):
    monkeypatch.setattr(kernels, "_numba_module", lambda: None)
    monkeypatch.delenv(kernels.ENV, raising=False)
    assert kernels.active() == "numpy"  # not installed: the numpy path, silently
    monkeypatch.setenv(kernels.ENV, "numba")
    with pytest.raises(UsageError, match="numba is not installed"):
        kernels.load("psl_repro.psl._compiled")


def test_a_pickled_library_keeps_its_backend():
    import pickle

    from psl_repro.baselines import _compiled as knn_kernels
    from psl_repro.psl import _compiled as psl_kernels

    psl, _ = _train("numba", 0)
    back = pickle.loads(pickle.dumps(psl))
    assert back._kernels is psl_kernels
    np.testing.assert_array_equal(back._arrays()["hits"], psl._arrays()["hits"])
    assert pickle.loads(pickle.dumps(_with_backend(psl, "numpy")))._kernels is None
    from psl_repro.baselines.knn import KNN, KNNParams

    knn = _with_backend(KNN(KNNParams(widths=(1.0, 1.0)), ("a",)), "numba")
    knn.fit([("a", np.arange(8.0).reshape(4, 2))])
    assert pickle.loads(pickle.dumps(knn))._kernels is knn_kernels
    assert pickle.loads(pickle.dumps(_with_backend(knn, "numpy")))._kernels is None


@pytest.mark.parametrize("dtype", [np.float64, np.float32])  # the classifier's and the analysis'
def test_the_sensory_classifier_finds_the_same_best_prototypes(dtype):
    from psl_repro.trials.goals import best_membership

    rng = np.random.default_rng(2)
    for trial in range(40):
        Q = np.round(rng.uniform(0.0, 6.0, (int(rng.integers(0, 60)), 20)), 1)  # rounded: ties happen
        P = np.round(rng.uniform(0.0, 6.0, (int(rng.integers(1, 200)), 20)), 1)
        if len(Q) and trial % 3 == 0:
            P[: len(P) // 2] = Q[rng.integers(0, len(Q), len(P) // 2)]  # exact matches, membership 1
        width = [2.0, 0.7, 3][trial % 3]  # 0.7 is inexact in float32: the quotient's rounding shows
        a = best_membership(P, Q, width, dtype=dtype, kernels=goal_kernels.load("numba"))
        b = best_membership(P, Q, width, dtype=dtype, chunk=37)
        np.testing.assert_array_equal(a[0], b[0])
        np.testing.assert_array_equal(a[1], b[1])


def test_a_float32_membership_is_float32_arithmetic():
    """The float32 kernel rounds as numpy does for float32 arrays: a case where float64
    arithmetic gives a different membership."""
    from psl_repro.trials.goals import best_membership

    P, Q = np.array([[0.0073] * 20]), np.array([[0.0] * 20])  # the quotient and 1 - it both round
    a = best_membership(P, Q, 0.7, dtype=np.float32, kernels=goal_kernels.load("numba"))[0][0]
    b = best_membership(P, Q, 0.7, dtype=np.float32)[0][0]
    q = np.float32(0.0073) / np.float32(0.7)
    assert a == b == np.float32(1) - q
    assert a != 1.0 - np.float64(q) and a != 1.0 - 0.0073 / 0.7


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_both_backends_refuse_the_same_histories(backend):
    psl, demos = _train(backend, 0)
    h = demos[0][1][:6].copy()
    h[-2] = np.nan
    with pytest.raises(ValueError, match="every dimension NaN"):
        psl.match(h)
    h[1, 2] = -np.inf  # an infinite value is named first, wherever it is
    with pytest.raises(ValueError, match="infinite"):
        psl.match(h)
    h = demos[0][1][:6].copy()
    h[:, 0] = np.nan  # a dimension missing everywhere is allowed
    assert psl.match(h).n_matching >= 0


def test_the_start_bench_calls_every_kernel():
    """``bench start`` times a workload that compiles (or loads) every kernel of every owner,
    so its cold start is the whole compile pause."""
    import importlib

    from psl_repro.benches.start import workload

    workload()
    owners = ["psl_repro.psl._compiled", "psl_repro.world._compiled", "psl_repro.trials._compiled",
              "psl_repro.baselines._compiled"]
    uncalled = []
    for name in owners:
        mod = kernels.load(importlib.import_module(name), "numba")
        for key, f in vars(mod).items():
            opts = getattr(getattr(f, "py_func", None), "__psl_kernel__", None)
            if opts is not None and "inline" not in opts and not f.signatures:
                uncalled.append(f"{name}.{key}")
    assert not uncalled, uncalled
