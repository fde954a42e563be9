"""Scale-out on Dask: a real `dask scheduler` and two `dask worker` processes on loopback give
the local numbers bit for bit."""

import pytest

from gcs.offline.bench.dask_cluster import DaskCluster
from gcs.tuning import StudySpec, TuneSpec, run_study, run_tune
from sim.errors import RangeError


@pytest.fixture(scope="module")
def cluster():
    with DaskCluster(workers=2, threads=1, numba_threads=1) as c:
        procs = list(c.procs)  # the scheduler and the workers (stop() forgets them)
        yield c
    assert len(procs) == 3 and all(p.poll() is not None for p in procs)  # all stopped with the cluster


def test_study_on_the_cluster_equals_local(cluster):
    base = {"gains": "paper-case2", "scenario": "paper2", "n_vehicles": 24, "chunk": 4, "seed": 9}
    local = run_study(StudySpec.from_json(base))
    remote = run_study(StudySpec.from_json({**base, "scheduler": cluster.address}))
    assert remote["per_run"] == local["per_run"]  # every run's every metric, to the bit
    assert remote["metrics"] == local["metrics"] and remote["envelope"] == local["envelope"]


def test_both_workers_took_part(cluster):
    from distributed import Client

    from gcs.tuning.evaluate import run_task
    from gcs.tuning.study import tasks_for

    spec = StudySpec.from_json({"n_vehicles": 8, "chunk": 1, "uncertainty": "none"})
    with Client(cluster.address, set_as_default=False) as c:
        futs = c.map(run_task, tasks_for(spec, False), pure=False)
        c.gather(futs)
        who = {w for ws in c.who_has(futs).values() for w in ws}
    assert len(who) == 2


def test_tune_on_the_cluster_equals_local(cluster):
    base = {"axes": ["depth"], "law": "case2", "n_trials": 8, "batch": 4, "n_vehicles": 2,
            "uncertainty": "default", "chunk": 3, "seed": 2}
    local = run_tune(TuneSpec.from_json(base))
    remote = run_tune(TuneSpec.from_json({**base, "scheduler": cluster.address}))
    assert remote["history"] == local["history"] and remote["best"] == local["best"]


@pytest.mark.slow
def test_an_unreachable_scheduler_is_a_clear_error():
    from gcs.offline.bench.launch import free_port

    spec = StudySpec.from_json({"n_vehicles": 1, "scheduler": f"tcp://127.0.0.1:{free_port()}"})
    with pytest.raises(RangeError) as e:
        run_study(spec)
    assert e.value.field == "scheduler" and "cannot connect" in str(e.value)
