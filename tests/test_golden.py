"""web/tests/golden.json (the values the dashboard's JavaScript is tested against) is exactly
what the station's Python gives today."""

from __future__ import annotations

import json
import math

from gcs.control.saturation import nl_term
from tests.write_golden import GOLDEN, dumps, golden


def test_the_committed_golden_file_is_current():
    assert GOLDEN.read_text(encoding="utf-8") == dumps(golden()), (
        "web/tests/golden.json is stale: run .venv/bin/python tests/write_golden.py and commit it")


def test_the_golden_values_cover_both_branches_of_the_law_and_every_segment():
    doc = json.loads(GOLDEN.read_text(encoding="utf-8"))
    finite = [c for c in doc["saturation"] if c["d"] is not None]
    assert finite and any(c["d"] is None for c in doc["saturation"])
    for c in finite:
        inside = [h for h in c["h"] if abs(h) <= c["d"]]
        outside = [h for h in c["h"] if abs(h) > c["d"]]
        assert c["d"] in c["h"] and inside and outside
        assert len(c["u"]) == len(c["h"])
        # continuity at |h| = d, where the two branches meet
        assert math.isclose(nl_term(c["d"], c["b"], c["d"], c["mu"]),
                            c["b"] * c["d"] ** c["mu"], rel_tol=1e-12)
    for c in doc["min_jerk"]:
        for (t0, _), (t1, _) in zip(c["points"], c["points"][1:], strict=False):
            assert any(t0 < t < t1 for t in c["t"]), (c["name"], t0, t1)
    assert {c["name"] for c in doc["min_jerk"]} >= {"paper depth_m", "paper yaw_deg"}
