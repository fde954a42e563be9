"""Gain sets of the saturation-based PD(+) law, validated, with the paper's presets.

One axis has ``b_p, d_p, mu_p`` (proportional term) and ``b_d, d_d, mu_d`` (derivative term),
in SI units on errors in m, m/s, rad, rad/s; ``d = inf`` (``None`` in JSON) is the linear case
(docs/paper.md §14). Optional integral action (``k_i``, with the integral term clamped to
``i_limit``) is the paper's future work and is off unless ``k_i > 0`` (docs/paper.md §12).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

from gcs.units import deg
from sim.errors import RangeError


class GainError(RangeError):
    """A gain outside its allowed range. ``field``, ``value`` and ``allowed`` name the problem."""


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

    def __post_init__(self):
        for name in ("b_p", "b_d"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise GainError(name, v, "(0, inf)")
        for name in ("d_p", "d_d"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or math.isnan(v) or v <= 0:
                raise GainError(name, v, "(0, inf] (null for inf)")
        for name in ("mu_p", "mu_d"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not math.isfinite(v) or not 0.0 <= v <= 1.0:
                raise GainError(name, v, "[0, 1]")
        for name in ("k_i", "i_limit"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise GainError(name, v, "[0, inf)")

    def to_json(self) -> dict:
        """JSON form: infinite d as null."""
        d = asdict(self)
        for k in ("d_p", "d_d"):
            if math.isinf(d[k]):
                d[k] = None
        return d

    @classmethod
    def from_json(cls, data: dict) -> AxisGains:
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

    def to_json(self) -> dict:
        return {"depth": self.depth.to_json(), "yaw": self.yaw.to_json()}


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


def load_gains(ref) -> GainSet:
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
