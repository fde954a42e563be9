"""The signals identification needs, read from a dive file, and why a dive cannot give them.

A dive's ``/telemetry`` channel holds, every tick, what the station measured (depth through its
filter, attitude, heading rate from the gyro) and the wrench the thrusters were commanded after
saturation (``tau_heave_n``, ``tau_yaw_nm``: the allocation's ``T f`` with each thruster
clipped). ``/commands`` holds the identification manoeuvres' markers. Everything is turned into
numpy columns here, once, in SI units and radians.

The depth recorded is the station's alpha-beta filter output (docs/paper.md §8), not the
pressure reading. The filter is inverted exactly (:func:`raw_depth`): with the recorded
filtered depth and rate of two successive ticks, the reading that produced them follows from
the filter's own update. Differentiating the filter's output instead would add its lag to every
acceleration.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from mcap.reader import make_reader

from gcs.recording import schemas
from gcs.recording.scan import inspect

#: telemetry fields the estimator reads, with the manoeuvre or setting that records them
NEEDED = ("t", "depth_m", "depth_rate_mps", "yaw_rate_dps", "roll_deg", "pitch_deg", "tau_heave_n",
          "tau_yaw_nm", "saturated", "armed", "auto_depth", "auto_heading")
MANOEUVRE_COMMAND = "start_identification"


class IdentificationError(ValueError):
    """The dive cannot give a meaningful estimate; the message says what is missing and which
    manoeuvre would provide it."""


@dataclass
class DiveData:
    path: Path
    metadata: dict
    columns: dict[str, np.ndarray]
    #: identification manoeuvres flown in the dive: {"t", "args"} of each marker
    manoeuvres: list[dict] = field(default_factory=list)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    @property
    def n(self) -> int:
        return len(self.columns["t"])

    @property
    def period_s(self) -> float:
        dt = np.diff(self.columns["t"])
        return float(np.median(dt)) if len(dt) else math.nan


def load(path: str | Path) -> DiveData:
    """Read a complete dive file. IdentificationError for a missing file, an incomplete one, no
    telemetry channel or telemetry without a needed field."""
    p = Path(path)
    if not p.is_file():
        raise IdentificationError(f"{p}: no such dive file")
    rows: list[dict] = []
    markers: list[dict] = []
    check = inspect(p)
    if check.state != "complete":
        # a damaged or cut-short file would fit a model to a dive with holes in it
        raise IdentificationError(f"{p.name} is {check.state} ({check.summary_text()}): start the station on "
                                  "its folder once, which salvages it into a new file, then identify that file")
    with open(p, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        topics = {c.topic for c in summary.channels.values()} if summary else set()
        if schemas.TELEMETRY not in topics:
            raise IdentificationError(f"{p.name} has no {schemas.TELEMETRY} channel: identification needs the "
                                      "station's telemetry of a dive (depth, attitude, rates, commanded thrust)")
        metadata = {m.name: schemas.meta_decode(m.metadata) for m in reader.iter_metadata()}
        # in file order: the recorder writes ticks in order, and the heap of a time-ordered read
        # costs more than the decoding
        for _, channel, m in reader.iter_messages(topics=[schemas.TELEMETRY, schemas.COMMANDS], log_time_order=False):
            d = json.loads(m.data)
            if channel.topic == schemas.TELEMETRY:
                rows.append(d)
            elif d.get("command") == MANOEUVRE_COMMAND:
                markers.append({"t": d.get("t"), "args": d.get("args", {})})
    if not rows:
        raise IdentificationError(f"{p.name}: the {schemas.TELEMETRY} channel is empty; fly a dive "
                                  "(arm, auto-depth and auto-heading on, the identification manoeuvre)")
    missing = [k for k in NEEDED if k not in rows[0]]
    if missing:
        raise IdentificationError(f"{p.name}: {schemas.TELEMETRY} lacks {', '.join(missing)}; a dive recorded "
                                  "by this station's version has them")
    rows.sort(key=lambda r: r["t"] if isinstance(r.get("t"), (int, float)) else 0.0)
    cols = {}
    for k in NEEDED:
        if k in ("saturated", "armed", "auto_depth", "auto_heading"):
            cols[k] = np.fromiter((bool(r[k]) for r in rows), bool, len(rows))
        else:
            cols[k] = np.fromiter((math.nan if r[k] is None else r[k] for r in rows), float, len(rows))
    for k in ("roll", "pitch"):
        cols[k] = np.radians(cols.pop(f"{k}_deg"))
    cols["yaw_rate"] = np.radians(cols.pop("yaw_rate_dps"))
    return DiveData(p, metadata, cols, markers)


def raw_depth(t: np.ndarray, z: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, float]:
    """The pressure depth readings behind an alpha-beta filter's recorded (depth, rate).

    The filter predicts z- = z[k-1] + w[k-1] dt and corrects z[k] = z- + alpha r,
    w[k] = w[k-1] + (beta/dt) r with r = reading - z-. Where both corrections are non-zero their
    ratio is alpha/beta = (2 - alpha)/alpha (Benedict-Bordner), which gives alpha; the reading is
    then z- + (z[k] - z-)/alpha. A tick where the filter restarted (a sensor gap: z[k] is the
    reading itself and w[k] = 0) is taken as it is. Returns (readings, alpha); the first sample
    has no predecessor and is NaN."""
    dt = np.diff(t)
    zp = z[:-1] + w[:-1] * dt
    dz = z[1:] - zp
    dw = (w[1:] - w[:-1]) * dt
    ok = (np.abs(dw) > 1e-12) & (np.abs(dz) > 1e-12)
    alpha = 0.5
    if ok.sum() >= 10:
        rho = np.median(dz[ok] / dw[ok])  # = alpha / beta = (2 - alpha) / alpha
        if np.isfinite(rho) and rho > 1.0:
            alpha = 2.0 / (1.0 + rho)
    out = np.full_like(z, np.nan)
    out[1:] = zp + dz / alpha
    restart = np.zeros(len(z), bool)
    restart[1:] = w[1:] == 0.0
    out[restart] = z[restart]
    return out, float(alpha)
