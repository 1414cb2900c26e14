"""Every seed of a run, derived from the run seed and the identity of what it seeds.

All derivations go through :func:`derive`: ``SeedSequence(run_seed, spawn_key=key)``, so a
seed depends on the run seed and its identity alone, never on execution order (README,
Reproducibility). The keys are fixed by today's logs: the golden tests
(``tests/test_provenance.py``) pin a value of each derivation, so changing a key, a name
hash or a bit layout below changes every log.

===================  ==========================================================  ===========
derivation           spawn key                                                   63-bit form
===================  ==========================================================  ===========
demo_seed            (sha256(behaviour)[:4] little-endian, repetition)             ``u64 >> 1``
trial_seed           (0x7419, crc32(condition), mode index, repetition)            ``(hi << 31) ^ lo``
verification_seed    (0x5EF1, crc32(behaviour), 0 for training / 1 + run)          ``u64 >> 1``
train_seed           (0x7EA1,)                                                     ``u64 >> 1``
gru_seed             (0x62E0,)                                                     ``u64 >> 1``
recognition_seed     (0x2EC0, 0 for all demonstrations / 1 + held-out demo_id)     ``u64 >> 1``
recognition_pair_seed  (0x2EC0, 1 + smaller demo_id, 1 + larger demo_id)        ``u64 >> 1``
novel_drive_seed     (0x40D7, crc32(route name))                                   ``u64 >> 1``
perturbation_rng     SeedSequence(trial seed, spawn_key=(0x9E27, crc32(name)))     a Generator
bootstrap_rng        SeedSequence(analysis seed, spawn_key=(0xB007, crc32(name)))  a Generator
rating_order         (0x2A7E, sha256(rater)[:4] little-endian, round index)        a permutation
===================  ==========================================================  ===========

A derived seed is then split into a thing's own generators by :func:`generators`.
"""

from __future__ import annotations

import hashlib
import zlib

import numpy as np

MODES = ("overt", "covert")  # the order of the mode index in trial seeds

_TRIAL, _VERIFICATION, _TRAIN, _RECOGNITION, _PERTURB, _NOVEL_DRIVE, _GRU = (0x7419, 0x5EF1, 0x7EA1, 0x2EC0, 0x9E27,
                                                                    0x40D7, 0x62E0)
_BOOTSTRAP = 0xB007
_RATING = 0x2A7E
_MASK63 = (1 << 63) - 1


def derive(run_seed: int, key: tuple[int, ...]) -> np.random.SeedSequence:
    return np.random.SeedSequence(int(run_seed), spawn_key=tuple(int(k) for k in key))


def _u64_half(ss: np.random.SeedSequence) -> int:
    return int(ss.generate_state(1, np.uint64)[0] >> np.uint64(1))


def sha_key(name: str) -> int:
    return int.from_bytes(hashlib.sha256(name.encode("utf-8")).digest()[:4], "little")


def crc_key(name: str) -> int:
    return zlib.crc32(name.encode())


def demo_seed(run_seed: int, behavior: str, repetition: int) -> int:
    """A demonstration's seed, from the run seed, its behaviour and repetition."""
    return _u64_half(derive(run_seed, (sha_key(behavior), repetition)))


def trial_seed(run_seed: int, condition: str, mode: str, repetition: int) -> int:
    """A trial's seed, from the run seed and the trial's identity (condition, mode, repetition)."""
    hi, lo = derive(run_seed, (_TRIAL, crc_key(condition), MODES.index(mode), repetition)).generate_state(2, np.uint32)
    return int((int(hi) << 31) ^ int(lo)) & _MASK63


def verification_seed(run_seed: int, behavior: str, repetition: int | None) -> int:
    """Seed of one demonstration-check run (``repetition``) or of the check's training (``None``)."""
    return _u64_half(derive(run_seed, (_VERIFICATION, crc_key(behavior), 0 if repetition is None else 1 + int(repetition))))


def train_seed(run_seed: int) -> int:
    """Seed of a run's training."""
    return _u64_half(derive(run_seed, (_TRAIN,)))


def gru_seed(run_seed: int) -> int:
    """Seed of the recurrent baseline's training: its validation demonstrations and initial weights."""
    return _u64_half(derive(run_seed, (_GRU,)))


def recognition_seed(run_seed: int, held_out: int | None) -> int:
    """Run seed of one ``recognize`` training: without demonstration ``held_out`` (None: on all)."""
    return _u64_half(derive(run_seed, (_RECOGNITION, 0 if held_out is None else 1 + int(held_out))))


def recognition_pair_seed(run_seed: int, a: int, b: int) -> int:
    """Run seed of ``recognize --nested``'s training without demonstrations ``a`` and ``b`` (the
    same model for outer fold a, inner fold b and outer fold b, inner fold a)."""
    lo, hi = sorted((int(a), int(b)))
    return _u64_half(derive(run_seed, (_RECOGNITION, 1 + lo, 1 + hi)))


def novel_drive_seed(run_seed: int, route: str) -> int:
    """Seed of ``recognize``'s teleoperated drive along novel route ``route`` (docs/recognition.md)."""
    return _u64_half(derive(run_seed, (_NOVEL_DRIVE, crc_key(route))))


def generators(seed: int, n: int) -> tuple[np.random.Generator, ...]:
    """``n`` independent generators spawned from one derived seed (trial: jitter, laser, PSL;
    demonstration: drive, laser)."""
    return tuple(np.random.default_rng(s) for s in np.random.SeedSequence(int(seed)).spawn(n))


def perturbation_rng(seed: int, name: str) -> np.random.Generator:
    """A trial's own stream for perturbation ``name`` (docs/perturbations.md): independent of the
    trial's jitter, laser and PSL generators, of the perturbation's level and of the learner."""
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(_PERTURB, crc_key(name))))


def bootstrap_rng(seed: int, name: str) -> np.random.Generator:
    """The analysis's own stream for resampling ``name`` (a claim part, a study level): the seed
    (cluster) bootstraps of analysis/verdicts.py and analysis/paired.py. Never used by a trial."""
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(_BOOTSTRAP, crc_key(name))))


def rating_order(seed: int, rater: str, round_index: int, n: int) -> np.ndarray:
    """The order in which ``rater`` sees ``n`` runs in rating round ``round_index`` (docs/explore.md,
    "Rating"): a permutation of 0..n-1 from the deck seed, the rater's name and the round, so each
    rater and each round has its own order and a rater who comes back gets the same one."""
    return np.random.default_rng(derive(seed, (_RATING, sha_key(rater), round_index))).permutation(int(n))


def as_generator(random_state, name: str = "random_state") -> np.random.Generator:
    """A numpy Generator from ``random_state``: an int seed (>= 0), None (fresh OS entropy, not
    reproducible) or a Generator (used as it is, so its draws continue); ValueError otherwise."""
    if isinstance(random_state, np.random.Generator):
        return random_state
    if random_state is None:
        return np.random.default_rng()
    if isinstance(random_state, (int, np.integer)) and not isinstance(random_state, bool) and random_state >= 0:
        return np.random.default_rng(int(random_state))
    raise ValueError(f"{name}: expected an integer seed >= 0, None or a numpy.random.Generator, got {random_state!r}")
