"""Golden values of every seed derivation (psl_repro/seeding.py): computed on the code before the
derivations moved into one module, so the logs of old and new code stay identical."""

from __future__ import annotations

import numpy as np

from psl_repro import seeding
from psl_repro.demos.record import _generators, demo_seed
from psl_repro.seeding import train_seed, verification_seed
from psl_repro.trials.conditions import trial_generators, trial_seed


def test_trial_seeds_are_pinned():
    assert trial_seed(0, "bed-kitchen", "overt", 0) == 5840874023163787660
    assert trial_seed(7, "storage-tv", "covert", 19) == 2949235738897360581


def test_demo_seeds_are_pinned():
    assert demo_seed(0, "GoOut", 2) == 3657128948284494830
    assert demo_seed(3, "ToKitchen", 0) == 1796079889133212990


def test_verification_seeds_are_pinned():
    assert verification_seed(0, "ToTV", None) == 8832193019050101661
    assert verification_seed(0, "ToTV", 9) == 1526915293852309419
    assert verification_seed(5, "GoOut", 0) == 5889347051865132155


def test_train_seeds_are_pinned():
    assert train_seed(0) == 6919869062672377136
    assert train_seed(2**40) == 3139398815671725698


def test_gru_seeds_are_pinned_and_apart_from_the_training_seeds():
    assert seeding.gru_seed(0) == 686994266898136786  # the recurrent baseline's (docs/baselines.md)
    assert seeding.gru_seed(2**40) == 5201845367482969284
    assert seeding.gru_seed(0) != train_seed(0)


def test_novel_drive_seeds_are_pinned():
    assert seeding.novel_drive_seed(0, "storage-tv") == 2728459102153533344
    assert seeding.novel_drive_seed(3, "bed-kitchen") == 6351786108128605742


def test_generators_are_pinned():
    assert [int(g.integers(1 << 62)) for g in trial_generators(123)] == [
        893056844781106894, 2550219403540390218, 3557464098168876856]
    assert [int(g.integers(1 << 62)) for g in _generators(456)] == [2944154480368538660, 4151964803780302058]


def test_every_derivation_is_63_bits_and_depends_on_its_identity():
    seeds = {seeding.trial_seed(1, "a-b", "overt", 0), seeding.trial_seed(1, "a-b", "covert", 0),
             seeding.demo_seed(1, "B", 0), seeding.verification_seed(1, "B", None),
             seeding.verification_seed(1, "B", 0), seeding.train_seed(1), seeding.recognition_seed(1, None),
             seeding.novel_drive_seed(1, "B"), seeding.novel_drive_seed(1, "a-b")}
    assert len(seeds) == 9 and all(0 <= s < 2**63 for s in seeds)
    assert all(isinstance(g, np.random.Generator) for g in seeding.generators(5, 4))


def test_recognition_pair_seed_is_symmetric_and_new():
    """recognize --nested: one model per pair, the same whichever of the two is the outer fold."""
    from psl_repro import seeding

    assert seeding.recognition_pair_seed(0, 3, 7) == seeding.recognition_pair_seed(0, 7, 3)
    assert seeding.recognition_pair_seed(0, 3, 7) != seeding.recognition_pair_seed(0, 3, 8)
    assert seeding.recognition_pair_seed(0, 3, 7) not in {seeding.recognition_seed(0, k) for k in (None, 3, 7)}
    a = seeding.bootstrap_rng(20160330, "claim/part").integers(0, 10**9, 3)
    b = seeding.bootstrap_rng(20160330, "claim/part").integers(0, 10**9, 3)
    c = seeding.bootstrap_rng(20160330, "claim/other").integers(0, 10**9, 3)
    assert (a == b).all() and not (a == c).all()
