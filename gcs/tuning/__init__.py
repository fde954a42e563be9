"""Batch closed-loop simulation: Monte-Carlo robustness studies and automatic gain tuning.

The paper tunes its gains by minimising ISTSE (the integral of t^2 e^2), then by hand; and asks,
in its scenario 2, how a gain set degrades when the plant is wrong. Both are thousands of
closed-loop runs of the station's own control tick against the simulator, which
:mod:`gcs.tuning.batch` runs compiled and in parallel (the same compiled law as
``StationCore.tick``), locally or on a Dask cluster (:mod:`gcs.tuning.cluster`).

Public interface (what ``gcs study``, ``gcs tune`` and the station's jobs API call)::

    from gcs.tuning import StudySpec, TuneSpec, run_study, run_tune

    spec = StudySpec.from_json({"gains": "paper-case2", "scenario": "paper2", "n_vehicles": 200,
                                "uncertainty": "default", "seed": 1, "spec": {"depth.rmse": 0.02}})
    result = run_study(spec, progress=callback, cancel=event)

    spec = TuneSpec.from_json({"axes": ["depth"], "law": "case2", "scenario": "paper1",
                               "n_trials": 500, "n_vehicles": 16, "robust": "mean", "seed": 1})
    result = run_tune(spec, progress=callback, cancel=event)

``from_json`` raises :class:`SpecError` (a :class:`sim.errors.RangeError`: ``field``, ``value``,
``allowed``) before anything runs. ``progress(done, total, best)`` is called from the calling
thread after every batch: ``done``/``total`` count closed-loop runs for a study and candidate
evaluations for a tune; ``best`` is None for a study and, for a tune, the best candidate so far
(``{"objective": float, "gains": GainSet JSON, "trial": int}``). ``cancel`` is anything with
``is_set()`` (a ``threading.Event``, a ``multiprocessing.Event``); it is checked between
batches, and a cancelled run returns what it has with ``"status": "cancelled"``.

Study result::

    {"kind": "study", "status": "done" | "cancelled", "spec": StudySpec.to_json(),
     "runs": int,                                   # runs completed
     "metrics": {"depth" | "yaw": {METRIC: {"mean", "p5", "p50", "p95", "worst"}}},
     "pass": {"fraction": float | None, "by_criterion": {"depth.rmse": float, ...}},
     "per_run": {"depth.rmse": [...], ...},         # one value per vehicle, in vehicle order
     "envelope": {"t": [...], "depth": {"ref", "p5", "p50", "p95", "min", "max"}, "yaw": {...}},
     "elapsed_s": float, "runs_per_s": float, "vehicle_seconds_per_s": float}

METRIC is ``rmse``, ``istse``, ``int`` (the paper's, sample sum of |tau| from 2 s), ``ss_err``
(mean |e| over the last 2 s), ``max_abs_err``, ``time_saturated_s``; depth in m, yaw in deg
(ISTSE in m^2 s^3 and rad^2 s^3, as the criterion is defined on the law's own errors).

Tune result::

    {"kind": "tune", "status": "done" | "cancelled", "spec": TuneSpec.to_json(),
     "evaluations": int, "best": {"trial", "objective", "values": [..], "feasible",
                                  "params": {"depth.b_p": ...}, "gains": GainSet JSON},
     "history": [{"trial", "params", "values", "objective", "feasible", "time_saturated_s"}],
     "convergence": [[evaluations, best objective so far], ...],
     "front": [{"trial", "istse", "int", "params"}] | None,    # two objectives only
     "comparison": {"tuned" | "paper-case1" | "paper-case2": {AXIS: {METRIC: stat}}},
     "elapsed_s": float}
"""

_SPEC_NAMES = ("SpecError", "StudySpec", "TuneSpec")


def __getattr__(name):
    """The specs load on first use, so importing ``gcs.tuning.cli`` for the command line's
    parser costs nothing."""
    if name in _SPEC_NAMES:
        from gcs.tuning import spec

        return getattr(spec, name)
    raise AttributeError(f"module 'gcs.tuning' has no attribute {name!r}")


def run_study(spec, progress=None, cancel=None) -> dict:
    """Fly ``spec.gains`` over ``spec.n_vehicles`` Monte-Carlo vehicles (see the module doc)."""
    from gcs.tuning.study import run_study as _run

    return _run(spec, progress=progress, cancel=cancel)


def run_tune(spec, progress=None, cancel=None) -> dict:
    """Search gains with Optuna on batches of closed-loop runs (see the module doc)."""
    from gcs.tuning.tune import run_tune as _run

    return _run(spec, progress=progress, cancel=cancel)


__all__ = ["SpecError", "StudySpec", "TuneSpec", "run_study", "run_tune"]
