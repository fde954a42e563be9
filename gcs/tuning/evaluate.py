"""From runs to numbers: the unit of work sent to a core or a Dask worker, and its metrics.

A :class:`Task` is a small, picklable description of a slice of a study or of one tuning batch
(the scenario, the vehicle file, the uncertainty and seed, the gain sets and which gain set
flies which Monte-Carlo vehicle); :func:`run_task` builds the rows, runs
:func:`gcs.tuning.batch.simulate` and returns per-run metrics. A worker therefore receives a few
kilobytes, not arrays, and redraws vehicle ``k`` exactly as the local run would
(:meth:`gcs.tuning.uncertainty.Uncertainty.vehicle`), so a cluster's numbers are the local ones.

Metrics per run and axis (``"depth.rmse"``, ...), on the errors the law sees (depth in m, yaw
wrapped, in rad for ISTSE and in degrees for the others, as ``gcs reproduce`` prints them):
``rmse`` over the whole run, ``istse`` = integral of t^2 e^2 (Visioli 2001, the paper's tuning
criterion), ``int`` = the paper's INT (sum of |tau| over the control samples from 2 s to the end,
docs/paper.md §5), ``ss_err`` = mean |e| over the last 2 s, ``max_abs_err``,
``time_saturated_s`` = time during which the thrusters could not deliver the axis's wrench.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gcs.control import metrics as m
from gcs.control.gains import GainSet
from gcs.tuning import batch as b
from gcs.tuning.scenario import Scenario
from gcs.tuning.uncertainty import Uncertainty
from sim.vehicle import load_vehicle

INT_FROM_S = 2.0  # the paper's t1 (docs/paper.md §5)
SS_WINDOW_S = 2.0
TRACE_RUNS = 1000  # runs whose depth and yaw trajectories a study keeps for its envelope
#: metric -> (display unit of depth, of yaw)
UNITS = {"rmse": ("m", "deg"), "istse": ("m^2 s^3", "rad^2 s^3"), "int": ("N", "N m"),
         "ss_err": ("m", "deg"), "max_abs_err": ("m", "deg"), "time_saturated_s": ("s", "s")}


def noise_seed(seed: int, k: int) -> int:
    """Sensor-noise seed of Monte-Carlo vehicle k: seed + k, so vehicle 0 of seed 1 flies with
    the noise of ``gcs reproduce`` (seed 1)."""
    return seed + k


@dataclass(frozen=True)
class Task:
    scenario: Scenario
    vehicle: str
    uncertainty: Uncertainty
    seed: int
    gains: tuple[GainSet, ...]
    pairs: tuple[tuple[int, int], ...]  # (gain set index, Monte-Carlo vehicle index) per run
    traces: bool = False


def run_specs(task: Task) -> list[b.RunSpec]:
    nominal = load_vehicle(task.vehicle)
    plants: dict[int, object] = {}
    runs = []
    for gi, k in task.pairs:
        if k not in plants:
            plants[k] = task.uncertainty.vehicle(nominal, task.seed, k)
        runs.append(b.RunSpec(plant=plants[k], nominal=nominal, gains=task.gains[gi],
                              seed=noise_seed(task.seed, k)))
    return runs


def run_metrics(Y: np.ndarray, scenario: Scenario) -> dict[str, np.ndarray]:
    """Per-run metrics of a batch's recording Y (runs, ticks, NY)."""
    t = Y[0, :, b.Y_T]
    period = 1.0 / scenario.rate_hz
    end = t[-1]
    ss = m.window(t, end - SS_WINDOW_S, end)
    out = {}
    for axis, ie, itau, ishort, scale in (("depth", b.Y_EZ, b.Y_TAUZ, b.Y_SHORTZ, 1.0),
                                          ("yaw", b.Y_EYAW, b.Y_TAUYAW, b.Y_SHORTYAW, 180.0 / np.pi)):
        e = Y[:, :, ie]
        ed = e * scale
        out[f"{axis}.rmse"] = m.rmse(ed)
        out[f"{axis}.istse"] = m.istse(t, e)
        out[f"{axis}.int"] = m.int_samples(t, Y[:, :, itau], min(INT_FROM_S, end), end)
        out[f"{axis}.ss_err"] = np.mean(np.abs(ed[:, ss]), axis=1)
        out[f"{axis}.max_abs_err"] = np.max(np.abs(ed), axis=1)
        out[f"{axis}.time_saturated_s"] = np.sum(Y[:, :, ishort], axis=1) * period
    return out


def run_task(task: Task) -> dict:
    """Fly a task; ``{"metrics": {name: per-run array}, "traces": {...} | None}``."""
    Y = b.simulate(run_specs(task), task.scenario)
    res = {"metrics": run_metrics(Y, task.scenario), "traces": None}
    if task.traces:
        res["traces"] = {"t": Y[0, :, b.Y_T], "depth_ref": Y[0, :, b.Y_ZREF],
                         "yaw_ref": np.degrees(Y[0, :, b.Y_YAWREF]),
                         "depth": Y[:, :, b.Y_Z].astype(np.float32),
                         "yaw": np.degrees(Y[:, :, b.Y_YAW]).astype(np.float32)}
    return res
