"""Reading an oscillation from a step response: amplitude, period, decay per cycle.

This is the measuring instrument of the guided Case 2 assistant (:mod:`gcs.tuning.guided`):
each experiment steps the set-point and hands the error it watched to
:func:`detect_oscillation`, whose verdict (*sustained*, *died down*) ends the phases of the
procedure (:mod:`gcs.tuning.guided_procedure`). It is its own module because it is signal
processing alone: a pure function of a sampled signal, with numpy and scipy and nothing of the
gains, the procedure or the station, tested on signals whose answers are known
(docs/tuning-station.md, "Detection", says how it reads them).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Oscillation:
    """What a step response shows. Amplitudes are half peak-to-trough, in the error's unit."""

    amplitude: float  # mean of the last two half-cycle amplitudes (0 without any)
    period_s: float | None  # twice the mean time between alternate extrema
    half_cycles: int  # half-cycles of at least the detection threshold
    decay_per_cycle: float | None  # ratio of amplitudes one full cycle apart (geometric mean)
    sustained: bool  # it keeps oscillating to the end of the window without dying out
    died_down: bool  # at most one overshoot and one undershoot above the threshold
    threshold: float

    def to_json(self) -> dict:
        return dataclasses.asdict(self)


def _alternating(x: np.ndarray, threshold: float) -> list[int]:
    """Indices of the maxima and minima of ``x`` with a prominence of at least 2·threshold,
    in time order, forced to alternate (of two maxima in a row the higher is kept)."""
    # scipy.signal costs 0.7 s to import: loaded when first used, not by every station as it starts
    from scipy.signal import find_peaks

    peaks, _ = find_peaks(x, prominence=2.0 * threshold)
    troughs, _ = find_peaks(-x, prominence=2.0 * threshold)
    out: list[tuple[int, int]] = []
    for i, kind in sorted([(int(i), 1) for i in peaks] + [(int(i), -1) for i in troughs]):
        if out and out[-1][1] == kind:
            if kind * x[i] > kind * x[out[-1][0]]:
                out[-1] = (i, kind)
            continue
        out.append((i, kind))
    return [i for i, _ in out]


def detect_oscillation(t, e, *, threshold: float, sustained_decay: float = 0.9,
                       min_cycles: int = 2, died_half_cycles: int = 2) -> Oscillation:
    """The oscillation of the error ``e(t)`` after a set-point step.

    The analysis starts where the error first changes sign (the response has reached the
    reference). Extrema are found with ``scipy.signal.find_peaks`` by prominence, so sensor
    noise below ``threshold`` (half-amplitude) is ignored. It is *sustained* when there are at
    least ``min_cycles`` full cycles, the amplitude one cycle later is at least
    ``sustained_decay`` times the one before (geometric mean over the window), and the last
    extremum is within one and a half periods of the window's end; it has *died down* when at
    most ``died_half_cycles`` half-cycles reach the threshold.
    """
    t = np.asarray(t, dtype=float)
    e = np.asarray(e, dtype=float)
    none = Oscillation(0.0, None, 0, None, False, True, threshold)
    s = np.signbit(e)
    cross = np.nonzero(s[1:] != s[:-1])[0]
    if t.size < 3 or cross.size == 0:
        return none
    i0 = int(cross[0])
    x, tx = e[i0:], t[i0:]
    ext = _alternating(x, threshold)
    if len(ext) < 2:
        return none
    halves = np.abs(np.diff(x[ext])) / 2.0
    n = int(np.sum(halves >= threshold))
    period = float(2.0 * np.mean(np.diff(tx[ext]))) if len(ext) >= 3 else None
    decay = None
    if halves.size >= 3 and halves[0] > 0:
        decay = float((halves[-1] / halves[0]) ** (2.0 / (halves.size - 1)))
    amplitude = float(np.mean(halves[-2:]))
    reaches_end = period is not None and tx[-1] - tx[ext[-1]] <= 1.5 * period
    sustained = bool(n >= 2 * min_cycles and decay is not None and decay >= sustained_decay and reaches_end)
    return Oscillation(amplitude, period, n, decay, sustained, n <= died_half_cycles, threshold)
