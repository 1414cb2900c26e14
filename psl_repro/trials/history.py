"""Which events of a trial's history carry a motor part (Section 4.3; docs/psl.md, Trials).

The one statement of the rules, used online by the trial runner and offline by the analysis
(``analysis/lost_match.py``) when it rebuilds an overt run's events from its log:

- the first event has no command, ``e_1 = (∅, y_1)``, unless an overt run starts from a
  robot at rest (``overt_first_event = "at_rest"``: a zero command);
- after an overt step, the next event's motor part is the command PSL issued, except after a
  fallback step (the command was not PSL's, trials/fallback.py) or in a laser-only overt
  history (``overt_history = "sensors"``, the reference implementation).
"""

from __future__ import annotations

import numpy as np

from psl_repro import events as E


def first_event_has_motor(mode: str, overt_first_event: str) -> bool:
    return mode == "overt" and overt_first_event == "at_rest"


def next_event_has_motor(overt_history: str, fallback_step: bool) -> bool:
    """For an overt step: whether the event after it keeps its command."""
    return overt_history != "sensors" and not fallback_step


def history_window(events: np.ndarray, t: int, length: int) -> np.ndarray:
    """The history a prediction at step t sees: the newest ``length`` events up to ``e_t``
    (``length``: the learner's ``history_length``)."""
    return events[max(0, t + 1 - length) : t + 1]


def overt_events_from_log(u_lin, u_ang, laser, fallback, overt_history: str = "events",
                          overt_first_event: str = "no_command") -> np.ndarray:
    """The PSL events an overt runner built from its logged columns: ``e_t = (u[t-1], laser[t])``
    with the motor part NaN where the rules above say it has none."""
    ev = E.events_from_log(u_lin, u_ang, laser)
    if not first_event_has_motor("overt", overt_first_event):
        ev[0, E.MOTOR] = np.nan
    fb = np.asarray(fallback, bool)
    keep = np.array([next_event_has_motor(overt_history, bool(f)) for f in fb[:-1]], dtype=bool)
    ev[1:][~keep, E.MOTOR] = np.nan
    return ev
