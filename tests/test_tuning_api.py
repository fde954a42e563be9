"""Tuning in the station, over a real `gcs run`: jobs, the guided Case 2 assistant, user presets."""

import asyncio
import functools
import json
import os
import time

import httpx
import pytest
import websockets

from gcs.control.gains import PAPER_CASE2, AxisGains, GainSet
from gcs.offline.bench.launch import StationProcess
from gcs.offline.paper.reproduce import SCENARIOS, run_case
from tests import waiting
from tests.recording_files import read_dive, wait_for_dives

pytestmark = pytest.mark.station

#: The factor the guided assistant's depth gains must reach on scenario 1 against Table 4's
#: (ISTSE ratio; measured 0.60 here, see docs/tuning-station.md).
GUIDED_ISTSE_FACTOR = 1.0


@pytest.fixture(scope="module")
def station():
    s = StationProcess(time_scale=10.0, timeout=180.0)  # a loaded machine compiles slowly
    yield s
    s.stop()


#: jobs and guided experiments take minutes of a loaded machine's time, not seconds
wait_until = functools.partial(waiting.wait_until, timeout=120.0, poll=0.1)


def observer(station) -> httpx.Client:
    return httpx.Client(base_url=station.url, headers={"Authorization": f"Bearer {station.observer_token}"})


SMALL_TUNE = {"kind": "tune", "axes": ["depth"], "law": "case2", "scenario": "paper1", "n_trials": 20,
              "batch": 10, "n_vehicles": 1, "seed": 3}


def job_state(station, job_id):
    return station.client.get(f"/api/v1/tuning/jobs/{job_id}").json()


def ended(station, job_id):
    j = job_state(station, job_id)
    return j if j["state"] in ("done", "cancelled", "failed") else None


async def tuning_messages(url: str, until, timeout: float = 240.0) -> list[dict]:
    out = []
    async with websockets.connect(url, max_queue=None) as ws:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            msg = json.loads(await asyncio.wait_for(ws.recv(), timeout=timeout))
            if msg["type"] == "tuning" and "job" in msg:
                out.append(msg["job"])
                if until(msg["job"]):
                    return out
    raise AssertionError(f"no final tuning message in {timeout} s: {out[-1:]}")


def test_a_bad_spec_is_422_naming_field_value_and_range(station):
    c = station.client
    cases = [({"kind": "tune", "n_trials": 1}, "n_trials", 1, "integers in [2, 100000]"),
             ({"kind": "optimise"}, "kind", "optimise", "tune, study"),
             ({"kind": "study", "n_vehicles": 0}, "n_vehicles", 0, "integers in [1, 100000]"),
             ({"kind": "study", "scenario": "/etc/passwd"}, "scenario", "/etc/passwd", None),
             ({"kind": "tune", "axes": ["roll"]}, "axes", "roll", "depth, yaw"),
             # 100,000 vehicles x 30 s = 3,000,000 vehicle-seconds > the 2,000,000 budget:
             # at most 2,000,000 / 30 = 66,666 vehicles; a tune pays for every trial
             ({"kind": "study", "n_vehicles": 100_000}, "n_vehicles", 100_000, "n_vehicles <= 66666"),
             ({"kind": "tune", "n_trials": 1000, "n_vehicles": 100}, "n_vehicles", 100,
              "1000 x 100 x 30 s = 3,000,000 vehicle-seconds is over the station's budget of 2,000,000")]
    for body, field, value, allowed in cases:
        r = c.post("/api/v1/tuning/jobs", json=body)
        assert r.status_code == 422, (body, r.text)
        d = r.json()["detail"][0]
        assert (d["field"], d["value"]) == (field, value), d
        if allowed:
            assert allowed in d["msg"], d
    assert c.get("/api/v1/tuning/jobs").json() == []  # nothing was started
    with observer(station) as obs:
        assert obs.post("/api/v1/tuning/jobs", json=SMALL_TUNE).status_code == 403
        assert obs.get("/api/v1/tuning/jobs").status_code == 200


def test_a_tune_job_runs_in_a_lower_priority_worker_reports_progress_and_its_result(station):
    c = station.client
    url = station.ws_url("observer")
    msgs = {}

    async def watch():
        msgs["all"] = await tuning_messages(url, lambda j: j["state"] in ("done", "failed"))

    import threading

    t = threading.Thread(target=lambda: asyncio.run(watch()))
    t.start()
    time.sleep(1.0)  # the websocket is connected before the job starts
    r = c.post("/api/v1/tuning/jobs", json=SMALL_TUNE)
    assert r.status_code == 202, r.text
    job_id = r.json()["id"]
    # one job at a time
    r2 = c.post("/api/v1/tuning/jobs", json=SMALL_TUNE)
    assert r2.status_code == 409 and f"tuning job {job_id}" in r2.json()["detail"]
    running = wait_until(lambda: (j := job_state(station, job_id))["worker_pid"] and j, "the worker starting")
    pid = running["worker_pid"]
    status = c.get("/api/v1/status").json()
    assert pid not in (station.proc.pid, status["control_process"].get("pid"))
    assert os.getpriority(os.PRIO_PROCESS, pid) >= os.getpriority(os.PRIO_PROCESS, station.proc.pid) + 10
    j = wait_until(lambda: ended(station, job_id), "the job ending", timeout=600)
    t.join(timeout=60)
    assert j["state"] == "done", j
    assert (j["done"], j["total"], j["eta_s"]) == (20, 20, 0.0)
    res = j["result"]
    assert res["kind"] == "tune" and res["evaluations"] == 20 and len(res["history"]) == 20
    # best so far never gets worse, and the best is the history's minimum
    best = [b for _, b in res["convergence"]]
    assert best == sorted(best, reverse=True)
    assert res["best"]["objective"] == min(h["objective"] for h in res["history"] if h["feasible"])
    assert j["best"]["objective"] == res["best"]["objective"]
    # the websocket told the progress in order, ending with the result's state
    ws = msgs["all"]
    assert [m["id"] for m in ws] == [job_id] * len(ws)
    done = [m["done"] for m in ws]
    assert done == sorted(done) and ws[-1]["state"] == "done" and ws[-1]["done"] == 20
    # queued, then running (told before any progress), then done: never done before running
    states = [m["state"] for m in ws]
    assert states[0] == "queued" and states[-1] == "done", states
    assert set(states[1:-1]) == {"running"}, states
    assert j["started"] is not None and j["worker_pid"] == pid and j["started"] <= j["ended"]


def test_cancelling_a_job_stops_it_and_keeps_what_it_found(station):
    c = station.client
    body = {**SMALL_TUNE, "n_trials": 50_000, "batch": 10}  # within the station's job budget
    job_id = c.post("/api/v1/tuning/jobs", json=body).json()["id"]
    wait_until(lambda: job_state(station, job_id)["done"] >= 10, "a first batch")
    r = c.delete(f"/api/v1/tuning/jobs/{job_id}")
    assert r.status_code == 200 and r.json()["state"] in ("cancelling", "cancelled")
    j = wait_until(lambda: ended(station, job_id), "the job stopping", timeout=120)
    assert j["state"] == "cancelled" and j["result"]["status"] == "cancelled"
    assert 10 <= j["result"]["evaluations"] < 50_000
    assert c.delete("/api/v1/tuning/jobs/999").status_code == 404
    # the next job may start at once
    r = c.post("/api/v1/tuning/jobs", json={"kind": "study", "gains": "paper-case2", "n_vehicles": 4,
                                            "uncertainty": "default"})
    assert r.status_code == 202, r.text
    j = wait_until(lambda: ended(station, r.json()["id"]), "the study", timeout=300)
    assert j["state"] == "done" and j["result"]["runs"] == 4


def test_user_presets_are_validated_saved_and_applied_through_the_lease(station, tmp_path):
    c = station.client
    g = {"b_p": 30.0, "d_p": 0.05, "mu_p": 0.1, "b_d": 20.0, "d_d": 0.25, "mu_d": 0.2}
    r = c.put("/api/v1/gains/user-presets/pool-test", json={"depth": {**g, "mu_p": 1.5}})
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == "mu_p"
    r = c.put("/api/v1/gains/user-presets/paper-case1", json={"depth": g})
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == "name"
    assert c.put("/api/v1/gains/user-presets/pool-test", json={"depth": g}).status_code == 200
    assert c.get("/api/v1/gains/user-presets").json()["pool-test"]["depth"]["b_p"] == 30.0
    yaw_before = c.get("/api/v1/gains").json()["yaw"]
    r = c.post("/api/v1/gains/user-presets/pool-test/apply")
    assert r.status_code == 200
    assert r.json()["depth"]["b_p"] == 30.0 and r.json()["yaw"] == yaw_before  # only the saved axis
    with observer(station) as obs:
        assert obs.post("/api/v1/gains/user-presets/pool-test/apply").status_code == 403
    c.post("/api/v1/gains/preset", json={"name": "paper-case2"})
    assert c.delete("/api/v1/gains/user-presets/pool-test").status_code == 200
    assert c.post("/api/v1/gains/user-presets/pool-test/apply").status_code == 404


def test_a_preset_name_may_hold_spaces_and_a_bad_one_is_refused_with_the_rule(station, tmp_path):
    c = station.client
    g = {"b_p": 31.0, "d_p": 0.05, "mu_p": 0.1, "b_d": 20.0, "d_d": 0.25, "mu_d": 0.2}
    r = c.put("/api/v1/gains/user-presets/my%20first%20tune", json={"depth": g})
    assert r.status_code == 200, r.text
    assert c.get("/api/v1/gains/user-presets").json()["my first tune"]["depth"]["b_p"] == 31.0
    assert c.post("/api/v1/gains/user-presets/my%20first%20tune/apply").json()["depth"]["b_p"] == 31.0
    c.post("/api/v1/gains/preset", json={"name": "paper-case2"})
    assert c.delete("/api/v1/gains/user-presets/my%20first%20tune").status_code == 200
    rule = ("1 to 40 characters: letters A-Z a-z, digits, single spaces, '_', '.', '-', "
            "starting and ending with a letter or digit")
    # leading or trailing space, two spaces, a trailing newline (which a "$" would let through),
    # a dot first (a hidden file), 41 characters
    for sent, name in [("%20my%20tune", " my tune"), ("my%20tune%20", "my tune "), ("my%20%20tune", "my  tune"),
                       ("tune%0A", "tune\n"), (".tune", ".tune"), ("t" * 41, "t" * 41)]:
        r = c.put(f"/api/v1/gains/user-presets/{sent}", json={"depth": g})
        assert r.status_code == 422, (name, r.text)
        assert r.json()["detail"] == [{"field": "name", "value": name,
                                       "msg": f"name = {name!r} is not a preset name: {rule}"}]
    assert all(k.strip() == k and "\n" not in k for k in c.get("/api/v1/gains/user-presets").json())


def test_a_preset_name_cannot_leave_the_presets_file(tmp_path):
    from gcs.tuning.presets import UserPresets

    store = UserPresets(tmp_path / "presets.json")
    gains = {"depth": AxisGains.from_json(PAPER_CASE2.depth.to_json())}
    for bad in ("../presets", "a/b", "a\\b", "..", "a\x00b"):
        with pytest.raises(ValueError, match="is not a preset name"):
            store.save(bad, gains)
    store.save("my first tune", gains)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["presets.json"]
    assert list(UserPresets(tmp_path / "presets.json").all()) == ["my first tune"]


def test_simulate_flies_named_gain_sets_on_the_scenario(station):
    c = station.client
    c.post("/api/v1/gains/preset", json={"name": "paper-case2"})
    r = c.post("/api/v1/tuning/simulate", json={"scenario": "paper1", "gains": {
        "current": {}, "case1": {"depth": PAPER_CASE1_DEPTH}}}, timeout=300)
    assert r.status_code == 200, r.text
    out = r.json()
    want = run_case(PAPER_CASE2, SCENARIOS["scenario1"]).metrics()["istse_z"]
    assert out["current"]["metrics"]["depth"]["istse"] == pytest.approx(want, rel=1e-9)
    env = out["case1"]["envelope"]
    assert len(env["t"]) == len(env["depth"]["p50"]) == len(env["depth"]["ref"])
    r = c.post("/api/v1/tuning/simulate", json={"scenario": "paper1", "gains": {"x": {"depth": {
        **PAPER_CASE1_DEPTH, "b_p": -1}}}})
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == "b_p"


PAPER_CASE1_DEPTH = {"b_p": 70.0, "d_p": None, "mu_p": 1.0, "b_d": 5.0, "d_d": None, "mu_d": 1.0}


# --- the guided assistant ----------------------------------------------------------------------


def guided(station):
    return station.client.get("/api/v1/tuning/guided").json()


def act(station, action, **kw):
    r = station.client.post("/api/v1/tuning/guided/action", json={"action": action, **kw})
    assert r.status_code == 200, r.text
    return r.json()


def ready(station):
    g = guided(station)
    assert g["state"] not in ("failed", "aborted"), g["message"]
    return g if g["state"] in ("ready", "finished") else None


def hold_depth(station, depth=0.5):
    c = station.client
    c.post("/api/v1/gains/preset", json={"name": "paper-case2"})
    c.post("/api/v1/arm")
    c.put("/api/v1/modes", json={"auto_depth": True, "auto_heading": True})
    c.put("/api/v1/setpoint", json={"depth_m": depth})
    station.wait_for(lambda t: abs(t["depth_m"] - depth) < 0.01, timeout=60)


def test_guided_refusals(station):
    c = station.client
    c.post("/api/v1/disarm")
    r = c.post("/api/v1/tuning/guided", json={"axis": "depth"})
    assert r.status_code == 409 and "arm" in r.json()["detail"]
    hold_depth(station)
    r = c.post("/api/v1/tuning/guided", json={"axis": "depth", "step": -0.1})
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == "step"
    r = c.post("/api/v1/tuning/guided", json={"axis": "depth", "setpoint": 99.8})
    d = r.json()["detail"][0]
    assert r.status_code == 422 and (d["field"], d["value"]) == ("setpoint", 99.8) and "depth limit" in d["msg"]
    r = c.post("/api/v1/tuning/guided", json={"axis": "pitch"})
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == "axis"


def test_guided_undo_and_abort_restore_the_gains(station):
    c = station.client
    hold_depth(station)
    before = c.get("/api/v1/gains").json()
    r = c.post("/api/v1/tuning/guided", json={"axis": "depth", "setpoint": 0.5, "observe_s": 6.0})
    assert r.status_code == 201, r.text
    assert c.post("/api/v1/tuning/guided", json={"axis": "depth"}).status_code == 409  # one session
    wait_until(lambda: ready(station), "the set-point held")
    act(station, "accept", value=6.0)
    wait_until(lambda: ready(station) and guided(station)["steps"], "the first experiment")
    g = guided(station)
    assert g["steps"][0]["value"] == 6.0 and c.get("/api/v1/gains").json()["depth"]["b_p"] == 6.0
    assert g["proposal"]["value"] == 7.8  # 6 x 1.3
    act(station, "undo")
    wait_until(lambda: ready(station), "the undo done")
    assert c.get("/api/v1/gains").json() == before and guided(station)["steps"] == []
    act(station, "accept")
    r = c.post("/api/v1/tuning/guided/action", json={"action": "accept"})
    assert r.status_code == 409 and "running" in r.json()["detail"]  # one step at a time
    wait_until(lambda: guided(station)["state"] == "running", "the second experiment")
    g = act(station, "abort")
    assert g["state"] == "aborted"
    assert c.get("/api/v1/gains").json() == before
    r = c.post("/api/v1/tuning/guided/action", json={"action": "undo"})
    assert r.status_code == 409 and "aborted" in r.json()["detail"]


@pytest.mark.slow
def test_guided_case2_on_the_depth_axis_reaches_table_4s_istse(station, tmp_path):
    """Driven to its end: every step recorded in the dive, the gains it ends with within
    GUIDED_ISTSE_FACTOR of Table 4's ISTSE on scenario 1."""
    c = station.client
    c.post("/api/v1/disarm")  # a dive of its own
    hold_depth(station)
    after = c.get("/api/v1/events").json()[-1]["id"]
    assert c.post("/api/v1/tuning/guided", json={"axis": "depth", "setpoint": 0.5}).status_code == 201
    while True:
        g = wait_until(lambda: ready(station), "the next step", timeout=180)
        if g["state"] == "finished":
            break
        act(station, "accept")
    steps = g["steps"]
    phases = [s["phase"] for s in steps]
    assert phases == sorted(phases, key=["raise_b_p", "raise_b_d", "mu_p"].index)
    bp = [s for s in steps if s["phase"] == "raise_b_p"]
    assert bp[-1]["oscillation"]["sustained"] and not any(s["oscillation"]["sustained"] for s in bp[:-1])
    assert [s["value"] for s in bp] == sorted(s["value"] for s in bp)
    bd = [s for s in steps if s["phase"] == "raise_b_d"]
    assert bd[-1]["oscillation"]["died_down"] and all(s["gains"]["b_p"] == bp[-1]["value"] for s in bd)
    final = c.get("/api/v1/gains").json()["depth"]
    assert final["mu_p"] < final["mu_d"] and final["b_p"] == bp[-1]["value"] and final["b_d"] == bd[-1]["value"]
    events = [e for e in c.get("/api/v1/events", params={"after": after}).json() if e["code"] == "guided_tuning"]
    assert sum(f"step {s['index']} (" in e["message"] for s in steps for e in events) == len(steps)
    # the dive file holds every step among its events, and the final gains on /gains
    rid = next(r["id"] for r in c.get("/api/v1/recordings").json() if r["active"])
    c.post("/api/v1/disarm")
    wait_for_dives(c, lambda rows: any(r["id"] == rid and r["complete"] for r in rows), timeout=60)
    path = tmp_path / "dive.mcap"
    path.write_bytes(c.get(f"/api/v1/recordings/{rid}/mcap").content)
    dive = read_dive(path)
    recorded = [m for _, _, m in dive["messages"]["/events"] if m["kind"] == "guided_tuning"]
    assert [s["index"] for s in steps] == [k for k in range(1, len(steps) + 1)
                                           if any(f"step {k} (" in m["message"] for m in recorded)]
    assert dive["messages"]["/gains"][-1][2]["depth"] == final
    mine = run_case(GainSet(depth=AxisGains.from_json(final), yaw=PAPER_CASE2.yaw), SCENARIOS["scenario1"])
    paper = run_case(PAPER_CASE2, SCENARIOS["scenario1"])
    factor = mine.metrics()["istse_z"] / paper.metrics()["istse_z"]
    print(f"guided depth gains {final}: ISTSE factor against Table 4 on scenario 1 = {factor:.3f}")
    assert factor <= GUIDED_ISTSE_FACTOR


@pytest.mark.slow
def test_guided_stops_and_restores_the_gains_when_its_pilots_dashboard_closes(station):
    c = station.client
    hold_depth(station)
    before = c.get("/api/v1/gains").json()
    c.post("/api/v1/control/release")

    async def from_a_dashboard():
        async with websockets.connect(station.ws_url("pilot", name="tuner")) as ws:
            cid = json.loads(await ws.recv())["client_secret"]  # the REST identity of this dashboard
            headers = {"Authorization": f"Bearer {station.token}", "X-GCS-Client": cid}
            async with httpx.AsyncClient(base_url=station.url, headers=headers) as a:
                r = await a.post("/api/v1/tuning/guided", json={"axis": "depth", "setpoint": 0.5, "observe_s": 60.0})
                assert r.status_code == 201, r.text
                while (await a.get("/api/v1/tuning/guided")).json()["state"] != "ready":
                    await asyncio.sleep(0.1)
                await a.post("/api/v1/tuning/guided/action", json={"action": "accept", "value": 30.0})
                while (await a.get("/api/v1/gains")).json()["depth"]["b_p"] != 30.0:
                    await asyncio.sleep(0.1)

    asyncio.run(from_a_dashboard())  # the dashboard closes mid-experiment
    g = wait_until(lambda: (s := guided(station))["state"] == "failed" and s, "the session stopping")
    assert "dashboard" in g["message"] and "before the session" in g["message"]
    assert c.get("/api/v1/gains").json() == before
    wait_until(lambda: c.get("/api/v1/control").json()["holder"] is None,
               "the closed dashboard holding nothing")
