"""The sweep report's claims over seeds: counts of each verdict per claim, per variant."""

from __future__ import annotations

import pandas as pd

from analysis import verdicts as V
from psl_repro.sweep.report import claims_over_seeds


def test_claims_over_seeds_counts_each_verdict_per_variant():
    pts = pd.DataFrame({"point_id": ["a", "b", "c", "d"], "seed": [0, 1, 0, 1], "epochs": [1, 1, 8, 8]})
    verdicts = {"a": V.REPRODUCES, "b": V.DOES_NOT, "c": V.REPRODUCES, "d": V.REPRODUCES}
    pc = pd.DataFrame([{"point_id": p, "key": "k1", "claim": "claim one", "section": "7", "paper": "65 %",
                        "verdict": v} for p, v in verdicts.items()]
                      + [{"point_id": p, "key": "k2", "claim": "claim two", "section": "8", "paper": "82 %",
                          "verdict": V.NOT_MEASURABLE} for p in ("a", "c")])
    t = claims_over_seeds(pc, pts, ["epochs"])
    row = t[(t["epochs"] == "1") & (t["claim"] == "claim one")].iloc[0]
    assert row[V.REPRODUCES] == "1 of 2" and row[V.DOES_NOT] == "1 of 2" and row[V.PARTLY] == "0 of 2"
    row = t[(t["epochs"] == "8") & (t["claim"] == "claim one")].iloc[0]
    assert row[V.REPRODUCES] == "2 of 2" and row[V.DOES_NOT] == "0 of 2"
    row = t[(t["epochs"] == "8") & (t["claim"] == "claim two")].iloc[0]
    assert row[V.NOT_MEASURABLE] == "1 of 1"
    assert list(t["claim"][:2]) == ["claim one", "claim two"]  # the claims keep the paper's order
    assert claims_over_seeds(pc.iloc[0:0], pts, []).empty
