"""A real Dask cluster on loopback: `dask scheduler` and `dask worker` processes, stopped by PID.

The tests (Dask equals local, bit for bit) and ``gcs bench tune --dask`` (the overhead of a
cluster against in-process) both start one, the way a user would with the standard commands,
on free ports; this is the one place that knows how.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

from gcs.offline.bench.launch import ROOT, free_port


def _dask_command() -> list[str]:
    exe = Path(sys.executable).with_name("dask")
    return [str(exe)] if exe.exists() else [shutil.which("dask") or "dask"]


class DaskCluster:
    """``workers`` worker processes of ``threads`` threads each; numba inside each worker uses
    ``numba_threads`` (default: the cores divided among the workers)."""

    def __init__(self, workers: int = 2, threads: int = 1, numba_threads: int | None = None,
                 timeout: float = 60.0):
        self.port = free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        self.procs: list[subprocess.Popen] = []
        env = dict(os.environ)
        env.setdefault("PYTHONPATH", str(ROOT))
        n = numba_threads or max(1, (os.cpu_count() or 1) // workers)
        env["NUMBA_NUM_THREADS"] = str(n)
        # the workers' statistical profiler samples every thread 100 times a second: CPU taken
        # from the compiled batch for a picture nobody looks at here
        env.setdefault("DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED", "False")
        self.log_dir = Path(os.environ.get("TMPDIR", "/tmp"))
        dask = _dask_command()
        self._start(dask + ["scheduler", "--host", "127.0.0.1", "--port", str(self.port),
                            "--no-dashboard"], env, "scheduler")
        for i in range(workers):
            self._start(dask + ["worker", self.address, "--nthreads", str(threads), "--no-dashboard",
                                "--host", "127.0.0.1", "--name", f"w{i}"], env, f"worker{i}")
        try:
            self._wait(workers, timeout)
        except Exception:
            self.stop()
            raise

    def _start(self, cmd, env, name) -> None:
        log = open(self.log_dir / f"dask-{self.port}-{name}.log", "w")
        self.procs.append(subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT))

    def _wait(self, workers: int, timeout: float) -> None:
        from distributed import Client

        deadline = time.monotonic() + timeout
        while True:
            try:
                with Client(self.address, timeout=5, set_as_default=False) as c:
                    c.wait_for_workers(workers, timeout=max(1.0, deadline - time.monotonic()))
                    return
            except (OSError, TimeoutError):
                if time.monotonic() > deadline or any(p.poll() is not None for p in self.procs):
                    raise RuntimeError(f"the Dask cluster on {self.address} did not start "
                                       f"(logs in {self.log_dir}/dask-{self.port}-*.log)") from None
                time.sleep(0.2)

    def stop(self) -> None:
        """Workers first, then the scheduler; each by its PID, killed if it does not go."""
        for p in reversed(self.procs):
            if p.poll() is None:
                p.terminate()
        for p in reversed(self.procs):
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        self.procs.clear()

    def __enter__(self) -> DaskCluster:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()
