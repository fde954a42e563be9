"""Tuning and study jobs of the station: ``run_tune`` / ``run_study`` in a worker process.

A job is thousands of closed-loop runs: minutes of both cores. It must never run on the control
loop's thread or on the server's event loop, and it must not take the CPU from the control
process, so it runs in a :class:`concurrent.futures.ProcessPoolExecutor` whose workers lower
their own priority as they start (:func:`_worker_init`: ``os.nice`` by :data:`NICENESS`, and
``SCHED_BATCH`` where Linux has it). The control process runs at SCHED_FIFO when it may, and at
the default priority otherwise, so the scheduler hands the job only what the loop leaves
(the effect is measured by ``gcs bench loop``, configuration "tuning job").

Workers are started with ``spawn`` (a fork of a server with threads and an event loop is not
safe) and report through one :class:`multiprocessing.SimpleQueue`: "started", progress
``(done, total, best)`` after each batch as :func:`gcs.tuning.run_tune` calls it, and the result.
One pipe, written in the calling thread, keeps a job's messages in the order they were sent: a
``multiprocessing.Queue`` writes from a feeder thread that a worker busy compiling or computing
may not let run, and the pool's own result pipe is another pipe, so "started" could arrive
after the result and a job went from queued to done without ever being seen running.

Cancelling sets a multiprocessing event that ``run_tune``/``run_study`` check between batches;
they return what they have, marked ``"status": "cancelled"``. One job runs at a time (the API answers 409 to a second).

The same pool simulates a few named gain sets on a scenario for the dashboard's response
overlay (:meth:`JobManager.simulate`), through ``run_study`` on the nominal vehicle.
"""

from __future__ import annotations

import asyncio
import contextlib
import itertools
import logging
import math
import multiprocessing as mp
import os
import threading
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field

log = logging.getLogger(__name__)

#: How much lower than the server the workers run (``nice`` increment).
NICENESS = 10
KINDS = ("tune", "study")
#: Jobs kept for GET after they end (oldest forgotten first).
KEEP = 20
#: How long the result may take to be read off the job queue once the worker has returned
#: (it is already in the pipe; only a reader that died would let this pass).
RESULT_READ_S = 30.0
#: Progress messages to the dashboards: at most this often (plus the last one).
PUBLISH_EVERY_S = 0.2

_queue = None
_cancel = None


def _worker_init(q, cancel, niceness: int) -> None:
    """In each worker as it starts: lower its priority, keep the channels to the server."""
    global _queue, _cancel
    _queue, _cancel = q, cancel
    os.nice(niceness)
    with contextlib.suppress(AttributeError, OSError):
        os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))
    q.put(("worker", os.getpid(), os.nice(0)))


def _job(job_id: int, kind: str, spec_json: dict) -> None:
    """In a worker: parse the spec again (it crossed as JSON) and run it, reporting progress and
    then the result on the job queue (an exception comes back through the pool's future)."""
    from gcs.tuning import StudySpec, TuneSpec, run_study, run_tune

    spec = (TuneSpec if kind == "tune" else StudySpec).from_json(spec_json)
    run = run_tune if kind == "tune" else run_study

    def progress(done, total, best=None):
        _queue.put(("progress", job_id, int(done), int(total), best, time.time()))

    _queue.put(("started", job_id, os.getpid(), time.time()))
    _queue.put(("result", job_id, run(spec, progress=progress, cancel=_cancel)))


def _simulate(scenario, gains: dict[str, dict]) -> dict:
    """In a worker: each named gain set flown once on the nominal vehicle (no noise draw but
    the scenario's own seed), as a study of one vehicle keeping its trajectory."""
    from gcs.tuning import StudySpec, run_study

    out = {}
    for name, g in gains.items():
        spec = StudySpec.from_json({"gains": g, "scenario": scenario, "uncertainty": "none",
                                    "n_vehicles": 1, "traces": True})
        r = run_study(spec)
        out[name] = {"metrics": {a: {m: s["mean"] for m, s in ms.items()} for a, ms in r["metrics"].items()},
                     "envelope": r["envelope"]}
    return out


def json_safe(v):
    """NaN and infinities as null (JSON has neither; a browser's JSON.parse refuses them)."""
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, dict):
        return {k: json_safe(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [json_safe(x) for x in v]
    return v


@dataclass
class Job:
    id: int
    kind: str
    spec: dict  # as given (JSON), for the record
    state: str = "queued"  # queued | running | cancelling | done | cancelled | failed
    done: int = 0
    total: int = 0
    best: dict | None = None
    created: float = field(default_factory=time.time)
    started: float | None = None
    ended: float | None = None
    worker_pid: int | None = None
    error: str | None = None
    result: dict | None = None
    convergence: list = field(default_factory=list)  # [[done, best objective], ...] as it came
    #: set by the job queue's reader when the worker's result has been read
    outcome: asyncio.Future | None = field(default=None, repr=False, compare=False)

    @property
    def active(self) -> bool:
        return self.state in ("queued", "running", "cancelling")

    def eta_s(self, now: float | None = None) -> float | None:
        """Remaining wall time at the rate seen so far (None before the first batch)."""
        if self.started is None or self.done <= 0 or self.total <= 0 or not self.active:
            return None if self.active else 0.0
        elapsed = (now or time.time()) - self.started
        return max(0.0, elapsed * (self.total - self.done) / self.done)

    def to_json(self, *, result: bool = False) -> dict:
        now = time.time()
        out = {"id": self.id, "kind": self.kind, "state": self.state, "done": self.done, "total": self.total,
               "fraction": (self.done / self.total) if self.total else 0.0, "best": self.best,
               "eta_s": self.eta_s(now), "created": self.created, "started": self.started, "ended": self.ended,
               "elapsed_s": ((self.ended or now) - self.started) if self.started else 0.0,
               "worker_pid": self.worker_pid, "error": self.error, "convergence": self.convergence,
               "spec": self.spec}
        if result:
            out["result"] = self.result
        return json_safe(out)


class Busy(Exception):
    def __init__(self, job: Job):
        super().__init__(f"tuning job {job.id} ({job.kind}) is {job.state}: one job at a time; "
                         f"DELETE /api/v1/tuning/jobs/{job.id} cancels it")
        self.job = job


class JobManager:
    """The station's jobs: one running at a time, in a pool of low-priority worker processes."""

    def __init__(self, publish=None, workers: int = 2, niceness: int = NICENESS):
        self.publish = publish or (lambda msg: None)
        self.workers = workers
        self.niceness = niceness
        self.jobs: dict[int, Job] = {}
        self.worker_nice: dict[int, int] = {}
        self._ids = itertools.count(1)
        self._pool: ProcessPoolExecutor | None = None
        self._ctx = mp.get_context("spawn")
        self._queue = None
        self._cancel = None
        self._reader: threading.Thread | None = None
        self._last_publish = 0.0

    # --- the pool ----------------------------------------------------------------------------
    def _ensure_pool(self) -> ProcessPoolExecutor:
        if self._pool is None:
            self._queue = self._ctx.SimpleQueue()
            self._cancel = self._ctx.Event()
            self._pool = ProcessPoolExecutor(self.workers, mp_context=self._ctx, initializer=_worker_init,
                                             initargs=(self._queue, self._cancel, self.niceness))
            self._reader = threading.Thread(target=self._read, args=(asyncio.get_running_loop(),),
                                            name="tuning-progress", daemon=True)
            self._reader.start()
        return self._pool

    def _read(self, loop: asyncio.AbstractEventLoop) -> None:
        """In a thread of its own: the workers' messages handed to the event loop in the order
        they were sent. Its own thread, not the loop's default executor, so that a busy executor
        cannot hold a message back; :meth:`close` wakes it with ``None``."""
        q = self._queue
        while True:
            try:
                msg = q.get()
            except (EOFError, OSError):
                return
            if msg is None:
                return
            try:
                loop.call_soon_threadsafe(self._on_message, msg)
            except RuntimeError:  # the event loop has closed
                return

    def _on_message(self, msg: tuple) -> None:
        kind = msg[0]
        if kind == "worker":
            self.worker_nice[msg[1]] = msg[2]
            return
        job = self.jobs.get(msg[1])
        if job is None or not job.active:
            return  # a job forgotten, or ended by the station (it stopped)
        if kind == "result":
            if job.outcome is not None and not job.outcome.done():
                job.outcome.set_result(msg[2])
        elif kind == "started":
            job.worker_pid, job.started = msg[2], msg[3]
            if job.state == "queued":
                job.state = "running"
            self._publish(job, force=True)
        elif kind == "progress":
            _, _, done, total, best, _t = msg
            job.done, job.total = done, total
            if best is not None:
                job.best = best
                obj = best.get("objective") if isinstance(best, dict) else None
                if isinstance(obj, (int, float)) and math.isfinite(obj):
                    job.convergence.append([done, obj])
            self._publish(job)

    def _publish(self, job: Job, force: bool = False) -> None:
        now = time.monotonic()
        if not force and now - self._last_publish < PUBLISH_EVERY_S:
            return
        self._last_publish = now
        self.publish({"type": "tuning", "job": job.to_json()})

    # --- jobs --------------------------------------------------------------------------------
    def current(self) -> Job | None:
        return next((j for j in self.jobs.values() if j.active), None)

    def submit(self, kind: str, spec_json: dict) -> Job:
        """Start a job (the spec is already validated by the caller). Raises Busy."""
        busy = self.current()
        if busy is not None:
            raise Busy(busy)
        pool = self._ensure_pool()
        self._cancel.clear()
        job = Job(next(self._ids), kind, spec_json)
        job.outcome = asyncio.get_running_loop().create_future()
        self.jobs[job.id] = job
        for old in [j for j in self.jobs.values() if not j.active][:-KEEP or None]:
            del self.jobs[old.id]
        fut = pool.submit(_job, job.id, kind, spec_json)
        asyncio.get_running_loop().create_task(self._wait(job, asyncio.wrap_future(fut)), name=f"tuning-job-{job.id}")
        self._publish(job, force=True)
        return job

    async def _wait(self, job: Job, fut) -> None:
        try:
            await fut
            # the worker put its result on the job queue before it returned: it is in the pipe,
            # behind every "started" and progress message of the job
            result = await asyncio.wait_for(job.outcome, RESULT_READ_S)
        except asyncio.CancelledError:
            job.state, job.error = "cancelled", "the station stopped"
        except TimeoutError:
            job.state, job.error = "failed", "the worker returned but its result was never read"
        except Exception as exc:  # noqa: BLE001 - the job failed, the station did not
            log.warning("tuning job %d failed: %r", job.id, exc)
            job.state, job.error = "failed", f"{type(exc).__name__}: {exc}"
        else:
            job.result = result
            job.state = "cancelled" if result.get("status") == "cancelled" else "done"
            n = result.get("evaluations", result.get("runs"))
            if isinstance(n, int):
                job.done = n
                if job.state == "done":  # it ran all it was to run
                    job.total = n
            if result.get("best") is not None:
                job.best = {k: result["best"].get(k) for k in ("trial", "objective", "gains")}
        job.ended = time.time()
        self._publish(job, force=True)

    def cancel(self, job: Job) -> Job:
        if job.active:
            job.state = "cancelling"
            self._cancel.set()
            self._publish(job, force=True)
        return job

    async def simulate(self, scenario, gains: dict[str, dict]) -> dict:
        """Each named gain set's response on ``scenario`` (nominal vehicle), in a worker."""
        pool = self._ensure_pool()
        return json_safe(await asyncio.wrap_future(pool.submit(_simulate, scenario, gains)))

    def close(self) -> None:
        if self._cancel is not None:
            self._cancel.set()
        if self._reader is not None:
            with contextlib.suppress(OSError, ValueError):
                self._queue.put(None)  # wakes the thread that waits on the queue
            self._reader = None
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None
