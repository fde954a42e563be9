"""Where batches run: in this process (the default), or on a Dask distributed cluster.

``--scheduler tcp://HOST:PORT`` points at a cluster started with the standard commands::

    dask scheduler --port 8786
    dask worker tcp://HOST:8786 --nthreads 1     # on each machine, as many as wanted

The tasks (:class:`gcs.tuning.evaluate.Task`) are small descriptions; workers import this
package (install it on every machine, ``pip install 'l2rov-gcs[tuning]'``), rebuild the same
rows and return per-run metrics. Results are put back in task order, and every task's
arithmetic is independent of where it ran, so a cluster's numbers equal the local ones bit for
bit. Dask is the optional ``tuning`` extra, imported only when a scheduler is given.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator

from sim.errors import RangeError

TUNING_EXTRA = "pip install 'l2rov-gcs[tuning]' (dask, distributed, optuna)"


class Executor:
    """Runs ``fn`` over tasks and yields ``(index, result)`` as they finish."""

    def __init__(self, scheduler: str | None = None, *, timeout_s: float = 10.0):
        self.scheduler = scheduler
        self.client = None
        if scheduler is not None:
            try:
                from distributed import Client
            except ModuleNotFoundError:
                raise RangeError("scheduler", scheduler, "null (Dask is not installed: " + TUNING_EXTRA + ")",
                                 f"scheduler = {scheduler!r} needs Dask: {TUNING_EXTRA}") from None
            try:
                self.client = Client(scheduler, timeout=timeout_s, set_as_default=False)
            except (OSError, TimeoutError) as exc:
                raise RangeError("scheduler", scheduler, "the address of a running Dask scheduler",
                                 f"scheduler = {scheduler!r}: cannot connect ({exc})") from None

    def map(self, fn: Callable, tasks: Iterable, cancel=None) -> Iterator[tuple[int, object]]:
        tasks = list(tasks)
        if self.client is None:
            for i, t in enumerate(tasks):
                if cancel is not None and cancel.is_set():
                    return
                yield i, fn(t)
            return
        from distributed import as_completed

        futures = self.client.map(fn, tasks, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        try:
            with self.client.as_current():
                for f in as_completed(futures):
                    if cancel is not None and cancel.is_set():
                        return
                    yield index[f.key], f.result()
        finally:
            self.client.cancel(futures)

    def close(self) -> None:
        if self.client is not None:
            self.client.close()
            self.client = None

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
