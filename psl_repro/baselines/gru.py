"""A recurrent sequence model beside PSL and kNN: can any learner reenact a route covertly here?
(docs/baselines.md, "The recurrent baseline").

A GRU reads the event sequence ``e_t = (u_{t-1}, y_t)`` (a missing command is a flag, not a
number) together with the responsibilities λ of the contexts, and two linear heads on its
state predict the next event: the command head ``u_t`` (the inverse model, behaviour cloning)
and the forward head ``y_{t+1}`` (the next laser sectors). Trained on the demonstrations'
events under their contexts' λ (``lam_goal`` for the own context, ``lam_other`` for the others,
the paper's goal signal, Section 5), on the same targets as PSL (``skip``), each demonstration
once with its commands and once without (the overt laser-only history, docs/psl.md row 4).
Training needs PyTorch (the ``neural`` extra); prediction is numpy, so a model runs trials,
and gives the same bits in every worker, without it.

A generated percept has no recorded source, so ``sources()`` is -1 and the imagined place of
a run is the sensory place estimate (``place_estimate = "sensory"``,
``psl_repro/trials/places.py``).
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from psl_repro.errors import NotFittedError
from psl_repro.events import LASER_RANGE
from psl_repro.psl.library import EpochRecord, Prediction
from psl_repro.learner import context_names, responsibilities
from psl_repro.psl.npzfile import load_npz, save_npz
from psl_repro.seeding import as_generator

FILE_FORMAT = "psl_repro.gru/1"
INSTALL = 'pip install -e ".[neural]" (PyTorch 2.13.0, the CPU build: README)'
#: The whole history of a trial (longer than any step limit): the state carries it.
HISTORY = 1 << 20


class TorchMissing(RuntimeError):
    """Training a GRU needs PyTorch."""


def _torch():
    try:
        import torch
    except ImportError:
        raise TorchMissing(f"learner gru: needs PyTorch; install it with {INSTALL}") from None
    return torch


@dataclass(frozen=True)
class GRUParams:
    """widths: PSL's widths per dimension (the loss scales each dimension's error by them);
    hidden: GRU state size; chunk: steps per truncated-backpropagation update; max_epochs, patience: early stopping on the validation demonstrations;
    lr: Adam's step, times lr_decay after each epoch; input_noise: sd of the noise added to the
    standardised input sectors while training; lam_goal, lam_other: the λ a demonstration is trained under, and each context's
    own prediction is made under (its context lam_goal, the others lam_other)."""

    widths: tuple[float, ...]
    hidden: int = 48
    max_epochs: int = 60
    patience: int = 6
    chunk: int = 50
    lr: float = 0.005
    lr_decay: float = 0.95
    input_noise: float = 0.1
    lam_goal: float = 1.0
    lam_other: float = 0.1

    def __post_init__(self):
        w = np.asarray(self.widths, dtype=float)
        if w.ndim != 1 or w.size < 3 or not (np.isfinite(w) & (w > 0)).all():
            raise ValueError(f"widths: must be positive numbers (2 motor + sensors), got {self.widths!r}")
        object.__setattr__(self, "widths", tuple(float(x) for x in w))
        for name in ("hidden", "max_epochs", "patience", "chunk"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ValueError(f"{name}: must be an integer >= 1, got {v!r}")
            object.__setattr__(self, name, int(v))
        if not (np.isfinite(self.lr) and self.lr > 0):
            raise ValueError(f"lr: must be a positive number, got {self.lr!r}")
        if not (0 < self.lr_decay <= 1):
            raise ValueError(f"lr_decay: must lie in (0, 1], got {self.lr_decay!r}")
        if not (np.isfinite(self.input_noise) and self.input_noise >= 0):
            raise ValueError(f"input_noise: must be a number >= 0, got {self.input_noise!r}")

    def to_json(self) -> str:
        return json.dumps({"learner": "gru", **asdict(self)}, sort_keys=True)


_MOTOR = slice(0, 2)


class GRU:
    """GRU next-event predictor over named contexts (the Learner contract, psl_repro/learner.py).

    The state of a trial is carried from call to call: a call whose history extends the
    previous one by one event advances the state by that event; any other history is read
    from its start.
    """

    history_length = HISTORY
    place_estimate = "sensory"

    def __init__(self, params: GRUParams, contexts: Sequence[str], random_state=None):
        contexts = context_names(contexts)
        as_generator(random_state)  # refuses what is not a seed, None or a Generator
        self.random_state = random_state
        self.params = params
        self.contexts = contexts
        self._w = np.asarray(params.widths)
        self.facts: dict = {}
        self._weights: dict[str, np.ndarray] | None = None
        self._reset()

    def __len__(self) -> int:
        return 1  # one network: its one "hypothesis" drives every step

    # ------------------------------------------------------------------ inputs
    @property
    def n_inputs(self) -> int:
        return self._w.size + 1 + len(self.contexts)

    def _encode(self, ev: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """(T, D) events, (T, C) λ -> (T, n_inputs): standardised event (NaN -> 0), a flag for a
        missing command, λ."""
        ev = np.asarray(ev, dtype=float)
        z = (ev - self._weights["mean"]) / self._weights["scale"]
        missing = np.isnan(ev[:, _MOTOR]).any(axis=1, keepdims=True)
        return np.concatenate([np.nan_to_num(z, nan=0.0), missing.astype(float), lam], axis=1)

    def context_lam(self, context: int) -> np.ndarray:
        v = np.full(len(self.contexts), self.params.lam_other)
        v[context] = self.params.lam_goal
        return v

    # ------------------------------------------------------------------ training
    def fit(self, demos: Sequence[tuple[str, np.ndarray]], epochs: int = 0, progress=None, skip: int = 0) -> "GRU":
        """Train on ``demos`` = [(context, events (T, D)), ...]; returns the model, its epochs in
        ``records_``. ``random_state`` draws
        the validation demonstrations (one per context with two or more) and the initial weights.
        Phase 1 trains on the others and stops when the validation loss has not improved for
        ``patience`` epochs; phase 2 trains the same initial weights on every demonstration for
        phase 1's best number of epochs. ``epochs`` (> 0) caps both (PSL's signature; 0: the
        params' ``max_epochs``). One EpochRecord per phase-2 epoch; ``facts`` holds the curve."""
        torch = _torch()
        if isinstance(skip, bool) or not isinstance(skip, (int, np.integer)) or skip < 0:
            raise ValueError(f"skip: must be an integer >= 0, got {skip!r}")
        rng = as_generator(self.random_state)
        idx = {c: i for i, c in enumerate(self.contexts)}
        seqs = []
        for i, (c, ev) in enumerate(demos):
            if c not in idx:
                raise ValueError(f"demos[{i}]: unknown context {c!r} (known: {', '.join(self.contexts)})")
            ev = np.asarray(ev, dtype=float)
            if ev.ndim != 2 or ev.shape[1] != self._w.size or ev.shape[0] < skip + 2 or not np.isfinite(ev).all():
                raise ValueError(f"demos[{i}]: events must be finite with shape (T >= skip + 2, {self._w.size}), "
                                 f"got {ev.shape}")
            seqs.append((idx[c], ev))
        cap = int(epochs) if epochs and epochs > 0 else self.params.max_epochs
        t_all = time.perf_counter()
        allev = np.concatenate([ev for _, ev in seqs])
        self._weights = {"mean": allev.mean(axis=0), "scale": np.maximum(allev.std(axis=0), 1e-6)}
        by_ctx: dict[int, list[int]] = {}
        for i, (c, _) in enumerate(seqs):
            by_ctx.setdefault(c, []).append(i)
        val = sorted(int(rng.choice(v)) for v in by_ctx.values() if len(v) >= 2)
        train = [i for i in range(len(seqs)) if i not in val]
        torch_seed = int(rng.integers(0, 2**31 - 1))

        threads = torch.get_num_threads()
        det = torch.are_deterministic_algorithms_enabled()
        torch.set_num_threads(1)  # the same bits on every machine load (docs/baselines.md)
        torch.use_deterministic_algorithms(True)
        try:
            batch_tr = self._batch(torch, [seqs[i] for i in train], skip)
            batch_val = self._batch(torch, [seqs[i] for i in val], skip) if val else None
            curve = []
            best_epoch, best_val = cap, np.inf
            if batch_val is not None:
                net, opt = self._net(torch, torch_seed)
                best_epoch, stale = 0, 0
                for e in range(1, cap + 1):
                    tr, _ = self._epoch(torch, net, opt, batch_tr)
                    with torch.no_grad():
                        v = float(self._loss(torch, net, batch_val))
                    curve.append({"phase": 1, "epoch": e, "train_loss": tr, "val_loss": v})
                    if v < best_val - 1e-6:
                        best_val, best_epoch, stale = v, e, 0
                    else:
                        stale += 1
                        if stale >= self.params.patience:
                            break
                best_epoch = max(best_epoch, 1)
            net, opt = self._net(torch, torch_seed)
            batch_all = self._batch(torch, seqs, skip)
            records = []
            for e in range(1, best_epoch + 1):
                t0 = time.perf_counter()
                tr, hits = self._epoch(torch, net, opt, batch_all)
                curve.append({"phase": 2, "epoch": e, "train_loss": tr})
                rec = EpochRecord(e, 1, hits, time.perf_counter() - t0)
                records.append(rec)
                if progress is not None:
                    progress(rec)
            self._weights.update({k: v.detach().double().numpy().copy() for k, v in net.state_dict().items()})
        finally:
            torch.set_num_threads(threads)
            torch.use_deterministic_algorithms(det)
        self.facts = {"validation_demos": val, "best_epoch": best_epoch, "best_val_loss": float(best_val),
                      "train_seconds": time.perf_counter() - t_all, "curve": curve, "skip": int(skip)}
        self._reset()
        self.records_ = records
        return self

    def _net(self, torch, seed: int):
        torch.manual_seed(seed)
        net = _Net(torch, self.n_inputs, self.params.hidden, self._w.size)
        return net, torch.optim.Adam(net.parameters(), lr=self.params.lr)

    def _batch(self, torch, seqs, skip: int):
        """Every sequence twice (with its commands, and without: the laser-only history), padded:
        inputs (B, T-1, I), targets (B, T-1, D) scaled by the widths, mask of the taught targets."""
        xs, ys, ms = [], [], []
        for c, ev in seqs:
            lam = np.tile(self.context_lam(c), (len(ev) - 1, 1))
            for motor in (True, False):
                e = ev[:-1].copy()
                e[0, _MOTOR] = np.nan  # e_1 = (∅, y_1), Section 4.3
                if not motor:
                    e[:, _MOTOR] = np.nan
                xs.append(self._encode(e, lam))
                ys.append(self._target(ev))
                m = np.zeros(len(ev) - 1)
                m[skip:] = 1.0  # output t predicts e_{t+1}; PSL's first target is e_{1+skip}
                ms.append(m)
        T = max(len(x) for x in xs)
        pad = (lambda a, k: np.pad(a, [(0, T - len(a))] + [(0, 0)] * (a.ndim - 1)))
        f = (lambda arrs: torch.tensor(np.stack([pad(a, T) for a in arrs]), dtype=torch.float32))
        return f(xs), f(ys), f(ms)

    def _loss(self, torch, net, batch):
        x, y, m = batch
        return self._err(torch, net(x)[0], y, m) / m.sum()

    def _epoch(self, torch, net, opt, batch) -> float:
        """One pass of truncated backpropagation through time: chunks of ``chunk`` steps in order,
        the state carried from chunk to chunk (exact forward, gradients cut between chunks), one
        Adam step per chunk. Returns the epoch's mean loss over the taught targets and the share
        of them predicted (before the chunk's step) within every width in every dimension."""
        x, y, m = batch
        h, total, count, hits = None, 0.0, 0.0, 0.0
        L = self.params.chunk
        for k in range(0, x.shape[1], L):
            xin = x[:, k:k + L]
            if self.params.input_noise > 0:  # robustness to its own imperfect percepts when fed back
                xin = xin.clone()
                xin[..., 2:self._w.size] += self.params.input_noise * torch.randn(xin[..., 2:self._w.size].shape)
            out, h = net(xin, h)
            h = h.detach()
            mk = m[:, k:k + L]
            n = float(mk.sum())
            if n == 0:
                continue
            loss = self._err(torch, out, y[:, k:k + L], mk) / n
            opt.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(net.parameters(), 1.0)
            opt.step()
            total, count = total + float(loss.detach()) * n, count + n
            within = ((out.detach() - y[:, k:k + L]).abs() < 1.0).all(dim=-1)  # errors are in widths
            hits += float((within * mk).sum())
        for g in opt.param_groups:
            g["lr"] *= self.params.lr_decay
        return total / max(count, 1.0), hits / max(count, 1.0)

    def _target(self, ev: np.ndarray) -> np.ndarray:
        """What the heads learn, in widths: the next command, and the change of the sensors
        from e_t to e_{t+1} (added back to y_t when predicting)."""
        return (ev[1:] - self._weights["mean"]) / self._w

    @staticmethod
    def _err(torch, out, y, m):
        err = (out - y) ** 2  # (B, T, D), in widths
        per_step = err[..., :2].mean(-1) + err[..., 2:].mean(-1)  # the command head and the forward head alike
        return (per_step * m).sum()

    # ------------------------------------------------------------------ prediction (numpy)
    def _reset(self) -> None:
        self._seen = np.zeros((0, self._w.size))
        self._state = None  # (C + 1, H) after the seen events: row 0 the caller's λ, row 1 + c context c's
        self._last = None  # (λ, state before the last seen event, outputs)

    def _step(self, h: np.ndarray, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One GRU step (PyTorch's equations) for every row, from the current sensors ``y``;
        returns (new state, predicted events)."""
        W = self._weights
        H = self.params.hidden
        gi = x @ W["gru.weight_ih_l0"].T + W["gru.bias_ih_l0"]
        gh = h @ W["gru.weight_hh_l0"].T + W["gru.bias_hh_l0"]
        r = 1.0 / (1.0 + np.exp(-(gi[:, :H] + gh[:, :H])))
        z = 1.0 / (1.0 + np.exp(-(gi[:, H:2 * H] + gh[:, H:2 * H])))
        n = np.tanh(gi[:, 2 * H:] + r * gh[:, 2 * H:])
        h = (1.0 - z) * n + z * h
        out = np.concatenate([h @ W["command.weight"].T + W["command.bias"],
                              h @ W["sensors.weight"].T + W["sensors.bias"]], axis=1) * self._w
        out += self._weights["mean"]
        out[:, 2:] = np.clip(out[:, 2:], 0.0, LASER_RANGE)  # a percept the laser can give
        return h, out

    def _lam(self, lam) -> np.ndarray:
        return responsibilities(lam, self.contexts)

    def _rows_lam(self, lv: np.ndarray) -> np.ndarray:
        return np.vstack([lv] + [self.context_lam(c) for c in range(len(self.contexts))])

    def predict_with_contexts(self, history, lam, rng=None) -> tuple[Prediction, dict[str, np.ndarray]]:
        """The next event after ``history`` (T, D) under ``lam``, and each context's own (under its
        training λ). Deterministic: ``rng`` is not used."""
        if self._weights is None or "command.weight" not in self._weights:
            raise NotFittedError("GRU: not fitted yet: call fit first, or GRU.load a saved one")
        h = np.asarray(history, dtype=float)
        if h.ndim != 2 or h.shape[1] != self._w.size or not len(h):
            raise ValueError(f"history: need (T >= 1, {self._w.size}) events, got {h.shape}")
        lv = self._lam(lam)
        n = len(self._seen)
        C = len(self.contexts)
        if (self._last is not None and len(h) == n and np.array_equal(self._last[0], lv)
                and np.array_equal(h, self._seen, equal_nan=True)):
            out = self._last[2]  # the same question again
        else:
            if len(h) == n and self._last is not None and np.array_equal(h[:-1], self._seen[:-1], equal_nan=True):
                state = self._last[1]  # the last event again, under another λ
            elif len(h) == n + 1 and self._state is not None and np.array_equal(h[:-1], self._seen, equal_nan=True):
                state = self._state  # one event on
            else:  # from the start, under this λ throughout
                state = np.zeros((C + 1, self.params.hidden))
                rows = self._rows_lam(lv)
                for x, y in zip(self._encode(h[:-1], np.tile(lv, (len(h) - 1, 1)))[:, :-C], h[:-1, 2:]):
                    state, _ = self._step(state, np.concatenate([np.tile(x, (C + 1, 1)), rows], axis=1), y)
            e = self._encode(h[-1:], lv[None])[0, :-C]
            new, out = self._step(state, np.concatenate([np.tile(e, (C + 1, 1)), self._rows_lam(lv)], axis=1), h[-1, 2:])
            self._seen = h.copy()
            self._state, self._last = new, (lv, state, out)
        if lv.sum() <= 0:
            return Prediction(None, 0, -1, 0, 0.0, 0.0, None), {c: out[1 + i].copy() for i, c in enumerate(self.contexts)}
        pred = Prediction(out[0].copy(), 1, 0, 1, 1.0, 1.0, None)
        return pred, {c: out[1 + i].copy() for i, c in enumerate(self.contexts)}

    # ------------------------------------------------------------------ facts, save / load
    def sources(self) -> np.ndarray:
        """(1, 2): a generated event has no recorded source."""
        return np.full((1, 2), -1, dtype=np.int64)

    def summary(self) -> dict:
        n_par = sum(int(v.size) for k, v in (self._weights or {}).items() if k not in ("mean", "scale"))
        return {"learner": "gru", "place_estimate": self.place_estimate, "n_hypotheses": 1,
                "hypotheses_per_context": {c: 1 for c in self.contexts}, "length_histogram": {1: 1},
                "mean_length": 1.0, "max_length": 1, "n_parameters": n_par,
                **{k: v for k, v in self.facts.items() if k != "curve"}}

    def save(self, path: str | Path) -> Path:
        if self._weights is None:
            raise NotFittedError("GRU: not fitted yet: call fit first")
        meta = {"format": FILE_FORMAT, "params": json.loads(self.params.to_json()), "contexts": list(self.contexts),
                "facts": {k: v for k, v in self.facts.items() if k not in ("curve", "train_seconds")}}
        return save_npz(path, meta, {k: np.asarray(v, dtype=np.float64) for k, v in sorted(self._weights.items())})

    @classmethod
    def load(cls, path: str | Path) -> "GRU":
        meta, data = load_npz(path, "GRU model", FILE_FORMAT)
        p = {k: v for k, v in meta["params"].items() if k != "learner"}
        g = cls(GRUParams(**{**p, "widths": tuple(p["widths"])}), meta["contexts"])
        g._weights = {k: np.asarray(v, dtype=np.float64) for k, v in data.items()}
        g.facts = dict(meta.get("facts", {}))
        g.records_ = []
        return g


def _Net(torch, n_in: int, hidden: int, n_out: int):
    class Net(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.gru = torch.nn.GRU(n_in, hidden, batch_first=True)
            self.command = torch.nn.Linear(hidden, 2)  # the inverse model: u_t
            self.sensors = torch.nn.Linear(hidden, n_out - 2)  # the forward model: y_{t+1}

        def forward(self, x, h0=None):
            h, hn = self.gru(x, h0)
            return torch.cat([self.command(h), self.sensors(h)], dim=-1), hn

    return Net()
