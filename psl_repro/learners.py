"""Fitting, saving and loading the learners a run can use (``run-all --learner psl|knn|gru``).

All implement the contract in ``psl_repro/learner.py``; the trial runner and the experiment
see only that, so nothing downstream branches on which learner it holds. Training moved
here from ``experiment.py`` so that the demonstration check (``verification.py``) and
``run-all`` share it without an import cycle.
"""

from __future__ import annotations

import hashlib
import json
import time
import zipfile
from pathlib import Path

import numpy as np
from tqdm import tqdm

from psl_repro import eventlog
from psl_repro.learner import LEARNERS, Learner
from psl_repro.seeding import train_seed


def check_learner(name: str) -> str:
    if name not in LEARNERS:
        raise ValueError(f"learner: unknown value {name!r} (known: {', '.join(LEARNERS)})")
    return name


def train_model(demos, epochs: int, seed: int, params=None, show: bool = False, label: str = "model training"):
    """Train PSL on ``demos`` under their behaviours' contexts (paper, Section 4; docs/psl.md);
    (model, epoch records, seconds). ``seed`` is the run seed (``seeding.train_seed``);
    ``label`` names the training in its progress lines (``model training epochs: 3/8``), so the
    demonstration check's trainings are not read as the model's."""
    from psl_repro.config import psl_params
    from psl_repro.demos.record import demo_training_set
    from psl_repro.psl import PSL

    training = demo_training_set(demos)
    contexts = tuple(dict.fromkeys(c for c, _ in training))
    psl = PSL(params or psl_params(), contexts, random_state=train_seed(seed))
    bar = tqdm(total=epochs, desc=label, unit="epoch", disable=not show, leave=False)
    from psl_repro.progress import Lines

    lines = Lines(f"{label} epochs", epochs, enabled=None if not show else False)  # off a terminal (docs/failure.md)

    def tick(rec):
        bar.update(1)
        bar.set_postfix(hypotheses=rec.n_hypotheses, correct=f"{rec.correct_fraction:.0%}")
        lines.tick()

    t0 = time.perf_counter()
    records = psl.fit(training, epochs=epochs, progress=tick).records_
    bar.close()
    return psl, records, time.perf_counter() - t0


def fit_knn(demos, widths, k: int = 1, selection: str | None = None, skip: int = 0):
    """A kNN baseline on ``demos``' events (``skip``: as PSL's training skip; ``selection``
    None: KNNParams' default, max); returns (model, records, seconds) like train_model."""
    from psl_repro.baselines.knn import KNN, KNNParams
    from psl_repro.demos.record import demo_training_set

    training = demo_training_set(demos)
    knn = KNN(KNNParams(widths=tuple(widths), k=k, **({} if selection is None else {"selection": selection})),
              tuple(dict.fromkeys(c for c, _ in training)))
    t0 = time.perf_counter()
    records = knn.fit(training, skip=skip).records_
    return knn, records, time.perf_counter() - t0


def fit_gru(demos, widths, seed: int, skip: int = 0, lam_goal: float = 1.0, lam_other: float = 0.1,
            max_epochs: int | None = None):
    """The recurrent baseline on ``demos``' events (``skip``: as PSL's training skip), its draws
    from ``seeding.gru_seed(seed)``; (model, records, seconds) like train_model. ``max_epochs``
    caps early stopping (None: GRUParams'). Needs PyTorch."""
    from psl_repro.baselines.gru import GRU, GRUParams
    from psl_repro.demos.record import demo_training_set
    from psl_repro.seeding import gru_seed

    training = demo_training_set(demos)
    gru = GRU(GRUParams(widths=tuple(widths), lam_goal=lam_goal, lam_other=lam_other),
              tuple(dict.fromkeys(c for c, _ in training)), random_state=gru_seed(seed))
    t0 = time.perf_counter()
    records = gru.fit(training, epochs=max_epochs or 0, skip=skip).records_
    return gru, records, time.perf_counter() - t0


def fit_learner(config, demos, epochs: int, seed: int, show: bool = False):
    """Train the run's learner (``config.learner``); (model, epoch records, seconds)."""
    from psl_repro.config import psl_params

    params = psl_params(config.psl_overrides)
    if config.learner == "gru":
        s = config.settings
        # PSL's epochs are not the network's: only an explicit --epochs caps its early stopping
        return fit_gru(demos, params.widths, seed, skip=params.train_skip, lam_goal=s.lam_goal, lam_other=s.lam_other,
                       max_epochs=config.epochs)
    if config.learner == "knn":
        return fit_knn(demos, params.widths, k=config.knn_k,
                       selection=config.psl_overrides.selection, skip=params.train_skip)
    return train_model(demos, epochs, seed, params=params, show=show)


def load_model(path: str | Path):
    """A PSL library, a kNN or a GRU baseline, by the format its file declares."""
    from psl_repro.baselines.gru import FILE_FORMAT as GRU_FORMAT, GRU
    from psl_repro.baselines.knn import FILE_FORMAT as KNN_FORMAT, KNN
    from psl_repro.psl import PSL

    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            fmt = json.loads(bytes(z["meta"]).decode()).get("format") if "meta" in z.files else None
    except (OSError, ValueError, zipfile.BadZipFile):
        fmt = None
    return KNN.load(path) if fmt == KNN_FORMAT else GRU.load(path) if fmt == GRU_FORMAT else PSL.load(path)


def model_id_of(path: Path) -> str:
    return "m-" + hashlib.sha256(path.read_bytes()).hexdigest()[:12]


def record_model(con, run_id: str | None, psl: Learner, records, seconds: float, path: Path, seed: int, log_dir: Path) -> str:
    model_id = model_id_of(path)
    summary = psl.summary()
    try:
        rel = str(path.resolve().relative_to(log_dir.resolve()))
    except ValueError:
        rel = str(path.resolve())
    with eventlog.transaction(con):
        eventlog.append(con, "models", {
            "model_id": [model_id], "run_id": [run_id], "n_hypotheses": [len(psl)],
            "epochs": [len(records)], "train_seconds": [seconds], "params_json": [psl.params.to_json()],
            "n_roots": [summary.get("n_roots")], "summary_json": [json.dumps(summary, sort_keys=True)],
            "model_file": [rel], "train_seed": [seed],
        })
        eventlog.append(con, "training_epochs", {
            "model_id": [model_id] * len(records),
            "epoch": [r.epoch for r in records],
            "n_hypotheses": [r.n_hypotheses for r in records],
            "correct_fraction": [r.correct_fraction for r in records],
            "seconds": [r.seconds for r in records],
        })
    return model_id
