"""Monte-Carlo vehicles: the nominal vehicle file perturbed by an uncertainty file.

An uncertainty file (TOML or JSON) has one table per uncertain parameter::

    [linear_damping]
    dist = "uniform"     # or "normal" (then sd, and optionally mean; truncated at 3 sd)
    mode = "relative"    # the value times (1 + draw); "absolute": the value plus the draw
    low = -0.2
    high = 0.2

Vector parameters are drawn per component. The parameters (:data:`PARAMETERS`) are those a
researcher is unsure of on a small ROV: added mass, damping, net buoyancy and the height of the
centre of buoyancy, the thrusters' lag and gain, and the sensors' noise levels. The default file
(``uncertainty.toml`` beside this module, documented in docs/tuning.md) ships with the project.

Vehicle ``k`` of a study with seed ``s`` is drawn from its own generator seeded by ``(s, k)``,
so it is the same vehicle whatever N, the batch size or the machine that runs it. The
controller never sees the draw: it keeps the nominal model, as the station does.
"""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sim.errors import RangeError
from sim.vehicle import Vehicle

DEFAULT_FILE = Path(__file__).with_name("uncertainty.toml")

#: parameter -> number of components
PARAMETERS = {
    "added_mass": 6,
    "linear_damping": 6,
    "quadratic_damping": 6,
    "net_buoyancy_n": 1,
    "cb_z_m": 1,
    "mass_kg": 1,
    "thruster_time_constant_s": 6,
    "thruster_gain": 6,
    "depth_noise_m": 1,
    "attitude_noise_deg": 1,
    "gyro_noise_dps": 1,
}
MAX_RELATIVE = 0.9  # a relative draw never takes a parameter below 10 % or past 190 % of nominal


@dataclass(frozen=True)
class Spread:
    name: str
    dist: str  # "uniform" | "normal"
    mode: str  # "relative" | "absolute"
    low: float = 0.0
    high: float = 0.0
    mean: float = 0.0
    sd: float = 0.0

    def draw(self, rng: np.random.Generator, n: int) -> np.ndarray:
        if self.dist == "uniform":
            d = rng.uniform(self.low, self.high, n)
        else:
            d = np.clip(rng.normal(self.mean, self.sd, n), self.mean - 3 * self.sd, self.mean + 3 * self.sd)
        if self.mode == "relative":
            d = np.clip(d, -MAX_RELATIVE, MAX_RELATIVE)
        return d


@dataclass(frozen=True)
class Uncertainty:
    name: str
    spreads: tuple[Spread, ...] = ()

    def to_json(self) -> dict:
        out = {}
        for s in self.spreads:
            d = {"dist": s.dist, "mode": s.mode}
            d.update({"low": s.low, "high": s.high} if s.dist == "uniform" else {"mean": s.mean, "sd": s.sd})
            out[s.name] = d
        return out

    def vehicle(self, nominal: Vehicle, seed: int, k: int) -> Vehicle:
        """Monte-Carlo vehicle ``k`` of a study seeded ``seed`` (k = -1 or no spreads: nominal)."""
        if not self.spreads or k < 0:
            return nominal
        rng = np.random.default_rng([seed, k])
        draws = {s.name: (s, s.draw(rng, PARAMETERS[s.name])) for s in self.spreads}
        return perturb(nominal, draws)


def _apply(value, spread: Spread, d):
    return value * (1.0 + d) if spread.mode == "relative" else value + d


def perturb(v: Vehicle, draws: dict) -> Vehicle:
    """The vehicle with each drawn perturbation applied (draws: name -> (Spread, values))."""
    ch: dict = {}
    for name in ("added_mass", "linear_damping", "quadratic_damping"):
        if name in draws:
            s, d = draws[name]
            ch[name] = tuple(float(_apply(x, s, di)) for x, di in zip(getattr(v, name), d, strict=True))
    for name in ("net_buoyancy_n", "mass_kg"):
        if name in draws:
            s, d = draws[name]
            ch[name] = float(_apply(getattr(v, name), s, d[0]))
    if "cb_z_m" in draws:
        s, d = draws["cb_z_m"]
        ch["cb_m"] = (v.cb_m[0], v.cb_m[1], float(_apply(v.cb_m[2], s, d[0])))
    if "thruster_time_constant_s" in draws or "thruster_gain" in draws:
        ths = []
        for i, th in enumerate(v.thrusters):
            c = {}
            if "thruster_time_constant_s" in draws:
                s, d = draws["thruster_time_constant_s"]
                c["time_constant_s"] = max(1e-3, float(_apply(th.time_constant_s, s, d[i])))
            if "thruster_gain" in draws:
                s, d = draws["thruster_gain"]
                c["max_forward_n"] = float(th.max_forward_n * (1.0 + d[i]))
                c["max_reverse_n"] = float(th.max_reverse_n * (1.0 + d[i]))
            ths.append(dataclasses.replace(th, **c))
        ch["thrusters"] = tuple(ths)
    sens = {}
    for name in ("depth_noise_m", "attitude_noise_deg", "gyro_noise_dps"):
        if name in draws:
            s, d = draws[name]
            sens[name] = max(0.0, float(_apply(getattr(v.sensors, name), s, d[0])))
    if sens:
        ch["sensors"] = dataclasses.replace(v.sensors, **sens)
    return v.with_changes(**ch)


def _num(field: str, v, allowed: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise RangeError(field, v, allowed, f"{field} = {v!r} is not a finite number in {allowed}")
    return float(v)


def uncertainty_from_dict(data: dict, name: str = "custom") -> Uncertainty:
    if not isinstance(data, dict):
        raise RangeError("uncertainty", data, "a table of parameters", f"uncertainty = {data!r} must be a table")
    spreads = []
    for pname, t in data.items():
        f = f"uncertainty.{pname}"
        if pname not in PARAMETERS:
            raise RangeError(f, pname, ", ".join(PARAMETERS),
                             f"{f}: unknown parameter; allowed: {', '.join(PARAMETERS)}")
        if not isinstance(t, dict):
            raise RangeError(f, t, "a table with dist, mode and its numbers")
        dist, mode = t.get("dist"), t.get("mode", "relative")
        if dist not in ("uniform", "normal"):
            raise RangeError(f"{f}.dist", dist, "uniform, normal")
        if mode not in ("relative", "absolute"):
            raise RangeError(f"{f}.mode", mode, "relative, absolute")
        rel = mode == "relative"
        lim = MAX_RELATIVE if rel else 1e6
        for k in t:
            if k not in ("dist", "mode", "low", "high", "mean", "sd"):
                raise RangeError(f"{f}.{k}", t[k], "dist, mode, low, high, mean, sd",
                                 f"{f}.{k}: unknown key; allowed: dist, mode, low, high (uniform), mean, sd (normal)")
        if dist == "uniform":
            lo = _num(f"{f}.low", t.get("low"), f"[{-lim:g}, {lim:g}]")
            hi = _num(f"{f}.high", t.get("high"), f"[low, {lim:g}]")
            if not -lim <= lo <= lim:
                raise RangeError(f"{f}.low", lo, f"[{-lim:g}, {lim:g}]")
            if not lo <= hi <= lim:
                raise RangeError(f"{f}.high", hi, f"[{lo:g}, {lim:g}]")
            spreads.append(Spread(pname, dist, mode, low=lo, high=hi))
        else:
            mean = _num(f"{f}.mean", t.get("mean", 0.0), f"[{-lim:g}, {lim:g}]")
            sd = _num(f"{f}.sd", t.get("sd"), f"[0, {lim / 3 if rel else lim:g}]")
            if not -lim <= mean <= lim:
                raise RangeError(f"{f}.mean", mean, f"[{-lim:g}, {lim:g}]")
            if not 0.0 <= sd <= (lim / 3 if rel else lim):
                raise RangeError(f"{f}.sd", sd, f"[0, {lim / 3 if rel else lim:g}]")
            spreads.append(Spread(pname, dist, mode, mean=mean, sd=sd))
    return Uncertainty(name, tuple(spreads))


def load_uncertainty(ref) -> Uncertainty:
    """``"default"`` (the shipped file), ``"none"`` (the nominal vehicle), a dict or a file path."""
    if isinstance(ref, Uncertainty):
        return ref
    if ref is None or ref == "none":
        return Uncertainty("none")
    if isinstance(ref, dict):
        return uncertainty_from_dict(ref)
    path = DEFAULT_FILE if ref == "default" else Path(str(ref))
    if not path.is_file():
        raise RangeError("uncertainty", ref, "default, none or an uncertainty file (.toml, .json)",
                         f"uncertainty = {ref!r} is not default, none or a file")
    text = path.read_text()
    data = json.loads(text) if path.suffix == ".json" else tomllib.loads(text)
    return uncertainty_from_dict(data, name="default" if ref == "default" else path.stem)
