"""The outcome words of a trial and the control step, defined once (docs/psl.md, Trials).

Every module that writes, reads or draws an outcome uses :class:`Outcome`; the log keeps
the words as text (its schema checks them), so SQL over the log reads them as strings.
"""

from __future__ import annotations

from enum import StrEnum


class Outcome(StrEnum):
    """What a trial reached: its goal's area, another goal, none, or (with no goal, the λ
    modes all and recognition, docs/recognition.md) some goal."""

    CORRECT = "correct"
    WRONG_GOAL = "wrong_goal"
    FAILED = "failed"
    REACHED = "reached"

    @property
    def label(self) -> str:
        """The word in tables and text: "other goal" for a wrong goal, else the word itself."""
        return "other goal" if self is Outcome.WRONG_GOAL else self.value


#: One control step in seconds (20 Hz, Section 5). The log's ``meta`` records it, and the
#: analysis reads it from there.
STEP_SECONDS = 0.05
