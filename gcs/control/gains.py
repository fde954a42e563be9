"""Gain sets of the saturation-based PD(+) law, validated, with the paper's presets.

One axis has ``b_p, d_p, mu_p`` (proportional term) and ``b_d, d_d, mu_d`` (derivative term),
in SI units on errors in m, m/s, rad, rad/s; ``d = inf`` (``None`` in JSON) is the linear case
(docs/paper.md §14). Optional integral action (``k_i``, with the integral term clamped to
``i_limit``) is the paper's future work and is off unless ``k_i > 0`` (docs/paper.md §12).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

from gcs.shared.units import deg
from sim.errors import RangeError


class GainError(RangeError):
    """A gain outside its allowed range. ``field``, ``value`` and ``allowed`` name the problem."""


#: The ranges a gain may take, with the reason a control engineer would give. They hold for every
#: vehicle the station flies (the L2ROV's thrusters give 65 N of heave and about 9 N·m of yaw,
#: a BlueROV2's 60 N and 23 N·m) with two orders of magnitude to spare, contain every preset, the
#: tuners' search boxes and the guided assistant's "D term off" (b_d = 1e-3), and keep the law's
#: arithmetic finite: the slope b d^(mu - 1) of the linear region is at most 1e8.
B_RANGE = (1e-3, 1e4)
D_RANGE = (1e-4, 1e3)
MU_RANGE = (0.0, 1.0)
I_RANGE = (0.0, 1e4)
_LIMITS = (
    (("b_p", "b_d"), B_RANGE, "b is what the term asks at a unit error (N or N·m): 1e4 is about a hundred "
                              "times the thrust of the vehicles flown (65 N of heave on the L2ROV), and below "
                              "1e-3 the term is under any thruster's resolution", False),
    (("d_p", "d_d"), D_RANGE, "d is the half-width of the linear region (m, m/s, rad or rad/s): below 1e-4 it is "
                              "under the sensors' resolution, above 1e3 beyond any error a vehicle can have "
                              "(null is the linear law)", True),
    (("mu_p", "mu_d"), MU_RANGE, "mu is the exponent of the saturation term (0: a hard saturation, 1: linear)",
     False),
    (("k_i", "i_limit"), I_RANGE, "the integral action asks at most 1e4 N or N·m, as b does (0: off)", False),
)


@dataclass(frozen=True)
class AxisGains:
    b_p: float
    d_p: float
    mu_p: float
    b_d: float
    d_d: float
    mu_d: float
    k_i: float = 0.0
    i_limit: float = 0.0

    def __post_init__(self) -> None:
        for names, (lo, hi), why, infinite in _LIMITS:
            for name in names:
                v = getattr(self, name)
                if isinstance(v, bool) or not isinstance(v, (int, float)) \
                        or not (lo <= v <= hi or (infinite and v == math.inf)):
                    allowed = f"[{lo:g}, {hi:g}]" + (" (null for inf)" if infinite else "")
                    raise GainError(name, v, allowed, f"{name} = {v} is outside the allowed range "
                                                      f"{allowed}: {why}")

    def to_json(self) -> dict[str, Any]:
        """JSON form: infinite d as null."""
        d = asdict(self)
        for k in ("d_p", "d_d"):
            if math.isinf(d[k]):
                d[k] = None
        return d

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> AxisGains:
        data = dict(data)
        for k in ("d_p", "d_d"):
            if k in data and data[k] is None:
                data[k] = math.inf
        return cls(**data)


@dataclass(frozen=True)
class GainSet:
    """Gains for the two closed-loop axes of the station."""

    depth: AxisGains
    yaw: AxisGains

    def to_json(self) -> dict[str, Any]:
        return {"depth": self.depth.to_json(), "yaw": self.yaw.to_json()}


#: The closed-loop axes, each with its AxisGains in a GainSet (REST: ``PUT /api/v1/gains/{axis}``).
AXES: tuple[str, ...] = tuple(f.name for f in fields(GainSet))

INF = math.inf

#: Table 3: linear PD+ (mu = 1, d = inf).
PAPER_CASE1 = GainSet(
    depth=AxisGains(b_p=70.0, d_p=INF, mu_p=1.0, b_d=5.0, d_d=INF, mu_d=1.0),
    yaw=AxisGains(b_p=11.0, d_p=INF, mu_p=1.0, b_d=1.5, d_d=INF, mu_d=1.0),
)

#: Table 4: NLPD+. The yaw d values of the table are degrees (docs/paper.md §3): 5.72 deg and
#: 14.32 deg/s, i.e. 0.0998 rad and 0.2499 rad/s.
PAPER_CASE2 = GainSet(
    depth=AxisGains(b_p=20.0, d_p=0.05, mu_p=0.1, b_d=13.0, d_d=0.25, mu_d=0.2),
    yaw=AxisGains(b_p=4.0, d_p=deg(5.72), mu_p=0.09, b_d=5.0, d_d=deg(14.32), mu_d=0.2),
)

PRESETS: dict[str, GainSet] = {"paper-case1": PAPER_CASE1, "paper-case2": PAPER_CASE2}


def preset(name: str) -> GainSet:
    try:
        return PRESETS[name]
    except KeyError:
        raise RangeError("name", name, ", ".join(PRESETS),
                         f"name = {name!r} is not a preset; allowed: {', '.join(PRESETS)}") from None


def load_gains(ref: object) -> GainSet:
    """A preset name, a gain file (JSON ``{"depth": {...}, "yaw": {...}}``, as ``gcs tune``
    writes it), or that content as a dict."""
    if isinstance(ref, GainSet):
        return ref
    if isinstance(ref, str) and ref in PRESETS:
        return PRESETS[ref]
    if isinstance(ref, str):
        path = Path(ref)
        if not path.is_file():
            raise RangeError("gains", ref, f"{', '.join(PRESETS)} or a gain file",
                            f"gains = {ref!r} is neither a preset ({', '.join(PRESETS)}) nor a file")
        try:
            ref = json.loads(path.read_text())
        except json.JSONDecodeError as exc:
            raise RangeError("gains", str(path), "a JSON gain file", f"gains: {path}: {exc}") from None
    if not isinstance(ref, dict) or not all(isinstance(ref.get(a), dict) for a in ("depth", "yaw")):
        raise RangeError("gains", ref, '{"depth": {...}, "yaw": {...}}',
                        'gains must name a preset or hold {"depth": {b_p, ...}, "yaw": {b_p, ...}}')
    axes = {}
    for a in ("depth", "yaw"):
        try:
            axes[a] = AxisGains.from_json({k: v for k, v in ref[a].items()})
        except RangeError as exc:
            raise RangeError(f"gains.{a}.{exc.field}", exc.value, exc.allowed) from None
        except TypeError as exc:
            raise RangeError(f"gains.{a}", ref[a], "b_p, d_p, mu_p, b_d, d_d, mu_d[, k_i, i_limit]",
                            f"gains.{a}: {exc}") from None
    return GainSet(**axes)
