"""Write web/tests/golden.json: values of the station's own saturation law and minimum-jerk
reference, which the dashboard's JavaScript re-computes for its plots, and the parts of the
schema document (gcs/server/api/schema.py) that the dashboard's logic reads.

    .venv/bin/python tests/write_golden.py

`node --test` (web/tests/unit.test.js) checks the JavaScript against this file, and
tests/test_golden.py checks that this file is what the Python gives today, so neither side can
drift from the other.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

if __name__ == "__main__" and __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gcs.control.gains import PAPER_CASE2, PRESETS, AxisGains, GainError  # noqa: E402
from gcs.control.reference import MinJerkTrajectory  # noqa: E402
from gcs.control.saturation import nl_term  # noqa: E402
from gcs.server.api.schema import paper_reference, schema_document  # noqa: E402

GOLDEN = Path(__file__).resolve().parents[1] / "web" / "tests" / "golden.json"


def _j(x: float):
    """JSON number, null for an infinite d."""
    return None if math.isinf(x) else x


def _laws() -> list[tuple[str, float, float, float]]:
    """(name, b, d, mu): every term of the presets, and the corners of the law."""
    out = []
    for name, gs in PRESETS.items():
        for axis in ("depth", "yaw"):
            g = getattr(gs, axis)
            out.append((f"{name} {axis} P", g.b_p, g.d_p, g.mu_p))
            out.append((f"{name} {axis} D", g.b_d, g.d_d, g.mu_d))
    out += [
        ("hard saturation (mu = 0)", 3.0, 0.2, 0.0),
        ("linear (mu = 1) with a finite d", 7.0, 0.3, 1.0),
        ("d infinite with mu < 1", 7.0, math.inf, 0.3),
        ("tiny d", 2.5, 1e-3, 0.5),
        ("large d", 40.0, 12.0, 0.7),
    ]
    return out


def _h_grid(d: float) -> list[float]:
    """h over [-4s, 4s] with s = d (or 1 for an infinite d), both sides of |h| = d, and exactly d."""
    s = 1.0 if math.isinf(d) else d
    hs = [s * k / 8.0 for k in range(-32, 33)]
    hs += [s * 1e-6, -s * 1e-6, 1e3 * s, -1e3 * s]
    if math.isfinite(d):
        hs += [d, -d, math.nextafter(d, math.inf), math.nextafter(-d, -math.inf)]
    return sorted(set(hs))


def saturation_cases() -> list[dict]:
    cases = []
    for name, b, d, mu in _laws():
        hs = _h_grid(d)
        cases.append({"name": name, "b": b, "d": _j(d), "mu": mu, "h": hs,
                      "u": [nl_term(h, b, d, mu) for h in hs]})
    return cases


def _trajectories() -> list[tuple[str, list[list[float]]]]:
    ref = paper_reference()
    return [
        ("paper depth_m", ref["depth_m"]),
        ("paper yaw_deg", ref["yaw_deg"]),
        ("one waypoint", [[2.0, -1.5]]),
        ("uneven segments", [[0.5, 3.0], [0.75, -2.0], [4.0, 10.0], [4.1, 9.5], [60.0, 0.0]]),
    ]


def min_jerk_cases() -> list[dict]:
    cases = []
    for name, pts in _trajectories():
        traj = MinJerkTrajectory(pts)
        t_end = pts[-1][0]
        ts = {-1.0, t_end + 1.0}
        ts.update(p[0] for p in pts)
        n = 240
        ts.update(-0.5 + (t_end + 1.0) * k / n for k in range(n + 1))
        ts = sorted(ts)
        cases.append({"name": name, "points": pts, "t": ts, "pos": [traj.sample(t).pos for t in ts]})
    return cases


def gain_checks() -> list[dict]:
    """Whether the station takes each of a few values for each gain field (null: infinity)."""
    base = PAPER_CASE2.depth.to_json()
    out = []
    for field in base:
        for v in (None, -1.0, 0.0, 1e-9, 0.5, 1.0, 1.0000001, 2.0, 1e6):
            try:
                AxisGains.from_json({**base, field: v})
                ok = True
            except GainError:
                ok = False
            out.append({"field": field, "value": v, "ok": ok})
    return out


def golden() -> dict:
    doc = schema_document()
    return {
        "about": "written by tests/write_golden.py from gcs.control.saturation, "
                 "gcs.control.reference and gcs.server.api.schema; do not edit",
        "saturation": saturation_cases(),
        "min_jerk": min_jerk_cases(),
        "gain_base": PAPER_CASE2.depth.to_json(),
        "gain_checks": gain_checks(),
        "schema": {"gains": doc["gains"], "trajectory": doc["trajectory"]},
    }


def _compact(x, indent: int = 0) -> str:
    """JSON with one line per list of numbers (a readable diff, a small file)."""
    pad = " " * indent
    if isinstance(x, dict):
        if not x:
            return "{}"
        items = [f'{pad} {json.dumps(k)}: {_compact(v, indent + 1)}' for k, v in x.items()]
        return "{\n" + ",\n".join(items) + f"\n{pad}}}"
    if isinstance(x, list) and any(isinstance(v, dict) for v in x):
        items = [f"{pad} {_compact(v, indent + 1)}" for v in x]
        return "[\n" + ",\n".join(items) + f"\n{pad}]"
    return json.dumps(x, allow_nan=False, separators=(", ", ": "))


def dumps(doc: dict) -> str:
    return _compact(doc) + "\n"


def main() -> int:
    GOLDEN.write_text(dumps(golden()), encoding="utf-8")
    print(f"wrote {GOLDEN}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
