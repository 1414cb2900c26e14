"""Explorer URLs for a trial, a step, or two trials side by side (for reports and notes).

The page keeps its view in the URL's fragment (docs/explore.md, "Sharing a view"):
``#a=trial:ID&step=K`` and, comparing, ``&b=trial:ID2``; a demonstration is ``demo:ID``.
"""

from __future__ import annotations

DEFAULT_BASE = "http://127.0.0.1:8765/"


def view_url(trial_id: int, step: int = 0, compare: int | None = None, base: str = DEFAULT_BASE,
             kind: str = "trial") -> str:
    if kind not in ("trial", "demo"):
        raise ValueError(f"kind: 'trial' or 'demo', got {kind!r}")
    url = f"{base.rstrip('/')}/#a={kind}:{int(trial_id)}&step={max(0, int(step))}"
    return url + (f"&b=trial:{int(compare)}" if compare is not None else "")
