"""Command-line option types of the explorer and simulate."""

from __future__ import annotations

from psl_repro.errors import UsageError


def int_option(name: str, lo: int, hi: int):
    """An argparse type refusing at parse time with one line naming the option and the value
    (the same contract as psl_repro/cli.py's options; kept here so the hook there stays small)."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise UsageError(f"{name}: not an integer: {text!r}") from None
        if not lo <= v <= hi:
            raise UsageError(f"{name}: must be {lo}..{hi}, got {v}")
        return v

    return parse
