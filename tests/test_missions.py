"""Missions flown by a real station (`gcs run` on the simulator, ten times faster than real time).

Every step type, timeouts and their actions, pause/resume/abort, the mission outliving the
client that started it, pre-emption by the pilot, a disarm and a failsafe, and the refusals of
a bad file. What the mission did is read back from the dive file (``/commands``, ``/mission``)
and from the events: vehicle times, not wall-clock windows.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from websockets.sync.client import connect

from gcs.control.gains import PAPER_CASE1, PAPER_CASE2
from gcs.mission import spec
from gcs.offline.bench.launch import StationProcess
from tests.mission_station import (
    PERIOD_S,
    client,
    finish_dive,
    mission_commands,
    mission_messages,
    quiet_client,
)
from tests.recording_files import foxglove_compatible, validator
from tests.stations import running

pytestmark = pytest.mark.station

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.fixture(scope="module")
def station(folder):
    yield from running("--recordings", str(folder), "--initial-depth", "0.3", "--pilot-lost-after", "1",
                       time_scale=10.0, timeout=120)


@pytest.fixture
def st(station):
    yield from quiet_client(station)


def wait(st, predicate, timeout=30.0):
    """Poll the current mission until predicate(state) holds."""
    deadline = time.monotonic() + timeout
    while True:
        state = st.missions()["current"]  # None until the first mission starts
        if state is not None and predicate(state):
            return state
        assert time.monotonic() < deadline, f"mission never reached the condition: {state}"
        time.sleep(0.02)


def events_after(st, first_id: int) -> list[dict]:
    return st.events(after=first_id)


def last_event_id(st) -> int:
    ev = st.events()
    return ev[-1]["id"] if ev else 0


def test_every_step_type_is_flown_as_the_stations_own_commands(st, folder):
    case2_depth = PAPER_CASE2.depth.to_json()
    mission = {"name": "all steps", "arm": True, "finish": "hold", "steps": [
        {"type": "preset", "name": "paper-case1"},
        {"type": "gains", "depth": case2_depth},
        {"type": "disturbance", "buoyancy_n": 1.0, "damping_scale": {"yaw": 1.5}},
        {"type": "goto", "depth_m": 0.3},
        {"type": "goto", "depth_m": 0.4, "yaw_deg": 30.0, "duration_s": 2.0},
        {"type": "trajectory", "depth_m": [[1.0, 0.45], [2.0, 0.5]]},
        {"type": "wait_settled", "depth_tol_m": 0.02, "yaw_tol_deg": 2.0, "for_s": 1.0, "timeout_s": 60},
        {"type": "hold", "duration_s": 2.0},
    ]}
    state = st.start_mission(mission)
    final = st.wait_mission(state["id"], timeout=60)
    assert final["outcome"] == "completed", final
    assert [s["state"] for s in final["steps"]] == ["done"] * 8
    # the environment and gains the steps set are the station's now
    assert st.disturbance()["buoyancy_n"] == 1.0 and st.disturbance()["damping_scale"]["yaw"] == 1.5
    g = st.gains()
    assert g["depth"].model_dump() == {**case2_depth, "d_p": case2_depth["d_p"], "d_d": case2_depth["d_d"]}
    assert g["yaw"].b_p == PAPER_CASE1.yaw.b_p
    st.set_disturbance()
    dive = finish_dive(st, folder)

    cmds = mission_commands(dive)
    assert [c["command"] for c in cmds] == ["arm", "set_modes", "apply_preset", "set_gains", "set_environment",
                                            "set_setpoint", "set_trajectory", "set_trajectory"]
    assert cmds[1]["args"] == {"auto_depth": True, "auto_heading": True}
    assert cmds[2]["args"] == {"preset": "paper-case1"}
    assert cmds[3]["args"]["depth"]["b_p"] == PAPER_CASE2.depth.b_p and cmds[3]["args"]["yaw"] is None
    assert cmds[4]["args"]["buoyancy_n"] == 1.0
    assert cmds[5]["args"] == {"depth_m": 0.3, "yaw_deg": None}
    assert cmds[6]["args"] == {"depth_m": [[2.0, 0.4]], "yaw_deg": [[2.0, 30.0]]}
    assert cmds[7]["args"] == {"depth_m": [[1.0, 0.45], [2.0, 0.5]], "yaw_deg": None}

    msgs = mission_messages(dive, state["id"])
    foxglove_compatible(dive["schemas"]["/mission"][2], "/mission")
    check = validator(dive["schemas"]["/mission"][2])
    for m in msgs:
        check.validate(m)
    events = [(m["event"], m["step"]) for m in msgs]
    expected = [("started", None)] + [e for i in range(8) for e in (("step_started", i), ("step_done", i))] \
        + [("completed", 7)]
    assert events == expected
    assert msgs[0]["mission"]["name"] == "all steps"
    times = {(m["event"], m["step"]): m["t"] for m in msgs}
    for i, length in ((4, 2.0), (5, 2.0), (7, 2.0)):  # timed steps last their time, to within a tick
        took = times["step_done", i] - times["step_started", i]
        assert length - 1e-6 <= took <= length + 2 * PERIOD_S + 1e-6, (i, took)
    for i in (0, 1, 2, 3):  # immediate steps end on the tick they started
        assert times["step_done", i] - times["step_started", i] <= 2 * PERIOD_S + 1e-6
    # settled: the last for_s before the step ended were all within the tolerances
    tel = [m for _, _, m in dive["messages"]["/telemetry"]]
    done = times["step_done", 6]
    window = [s for s in tel if done - 1.0 <= s["t"] <= done]
    assert len(window) >= 20 and all(abs(s["depth_err_m"]) <= 0.02 and abs(s["yaw_err_deg"]) <= 2.0
                                     for s in window)
    # the dive log says which mission the dive flew
    summary = st.recording(dive["id"])["summary"]
    assert [(m["name"], m["outcome"]) for m in summary["missions"]] == [("all steps", "completed")]
    row = next(r for r in st.recordings() if r["id"] == dive["id"])
    assert [m["name"] for m in row["missions"]] == ["all steps"]


@pytest.mark.parametrize("action,command", [("hold", "hold"), ("surface", "surface"), ("disarm", "disarm")])
def test_a_timeout_fires_its_action(st, folder, action, command):
    mission = {"name": f"timeout {action}", "arm": True, "steps": [
        {"type": "goto", "depth_m": 0.3},
        {"type": "wait_settled", "depth_tol_m": 1e-9, "yaw_tol_deg": 1e-9, "for_s": 5.0,
         "timeout_s": 1.5, "on_timeout": action}]}
    state = st.start_mission(mission)
    final = st.wait_mission(state["id"], timeout=60)
    assert final["outcome"] == "timed_out"
    assert final["reason"] == f"step 2 (wait_settled) did not finish within 1.5 s; {action}"
    assert final["steps"][1]["state"] == "timed_out"
    status = st.status()
    assert status["armed"] is (action != "disarm")
    assert status["failsafe"]["surfacing"] is (action == "surface")
    dive = finish_dive(st, folder)  # the dive the mission flew (the timeout may have ended it)
    assert mission_commands(dive)[-1]["command"] == command
    msgs = mission_messages(dive, state["id"])
    started = [m for m in msgs if m["event"] == "step_started"][1]
    took = next(m for m in msgs if m["event"] == "timed_out")["t"] - started["t"]
    assert 1.5 < took <= 1.5 + 2 * PERIOD_S + 1e-6


def test_pause_freezes_the_move_and_its_clock_resume_goes_on_abort_holds(st, folder):
    mission = {"name": "pause me", "arm": True, "steps": [
        {"type": "goto", "depth_m": 0.3, "yaw_deg": 0.0},
        {"type": "goto", "depth_m": 0.8, "duration_s": 6.0},
        {"type": "hold", "duration_s": 60.0}]}
    state = st.start_mission(mission)
    wait(st, lambda s: s["step_index"] == 1 and s["step"]["elapsed_s"] >= 2.0)
    paused = st.pause_mission(state["id"])
    assert paused["state"] == "paused" and paused["steps"][1]["state"] == "paused"
    frozen = paused["step"]["elapsed_s"]
    t_pause = st.latest().t
    refs = []
    st.wait_until(lambda s: refs.append(s.depth_ref_m) or s.t > t_pause + 2.0, timeout=30)
    assert max(refs) - min(refs) < 1e-9, "the reference moved while paused"
    assert 0.3 < refs[0] < 0.8
    assert st.mission()["step"]["elapsed_s"] == frozen
    assert st.resume_mission()["state"] == "running"
    wait(st, lambda s: s["step_index"] == 2)
    assert abs(st.setpoint().depth_m - 0.8) < 1e-6  # the resumed move reached its target
    aborted = st.abort_mission()
    assert aborted["outcome"] == "aborted" and aborted["reason"] == "aborted by a pilot; hold"
    assert st.trajectory()["active"] is False
    dive = finish_dive(st, folder)
    msgs = mission_messages(dive, state["id"])
    ev = [m["event"] for m in msgs]
    assert ev.index("paused") < ev.index("resumed") < ev.index("aborted")
    by = {m["event"]: m for m in msgs}
    goto = [m for m in msgs if m["step"] == 1]
    # the move's own time excludes the pause: it took its 6 s plus the time it was paused
    paused_for = by["resumed"]["t"] - by["paused"]["t"]
    took = goto[-1]["t"] - goto[0]["t"]
    assert paused_for >= 2.0
    assert abs(took - paused_for - 6.0) <= 3 * PERIOD_S
    cmds = mission_commands(dive)
    assert cmds[-1]["command"] == "hold" and cmds[-1]["args"] == {"depth": True, "heading": True}
    names = [c["command"] for c in cmds]
    # pause = hold; resume = the rest of the move re-timed from where it was paused
    i = names.index("hold")
    assert names[i + 1] == "set_trajectory"
    rows = cmds[i + 1]["args"]["depth_m"]
    assert len(rows) == 1 and rows[0][1] == 0.8 and 0.0 < rows[0][0] <= 4.0 + 1e-9


def test_the_mission_outlives_the_script_that_started_it(st, station, tmp_path):
    path = tmp_path / "long.yaml"
    path.write_text("name: outlive\narm: true\nsteps:\n  - {type: goto, depth_m: 0.4, duration_s: 2}\n"
                    "  - {type: hold, duration_s: 20}\n")
    env = {**os.environ, "GCS_URL": station.url, "GCS_TOKEN": station.token}
    proc = subprocess.Popen([sys.executable, "-m", "gcs.cli", "mission", "run", str(path)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        wait(st, lambda s: s["name"] == "outlive" and s["step_index"] == 1, timeout=120)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    final = st.wait_mission(timeout=60)
    assert final["name"] == "outlive" and final["outcome"] == "completed"


def test_the_mission_outlives_the_dashboard_and_counts_as_the_pilot(st, station):
    st.release_control()  # the dashboard below is the pilot in command
    first = last_event_id(st)
    with connect(station.ws_url("pilot", name="dash")) as ws:
        hello = json.loads(ws.recv(timeout=5))
        assert hello["control"]["you_hold"] is True
        dash = {"X-GCS-Client": hello.get("client_secret") or hello["client_id"]}
        r = station.client.post("/api/v1/missions", headers=dash, json={
            "name": "no pilot", "arm": True, "steps": [{"type": "hold", "duration_s": 40.0}]})
        assert r.status_code == 201 and r.json()["started_by"] == "dash"
    # the dashboard is gone: nobody holds control, and the no-pilot failsafe (1 s here) would act
    final = st.wait_mission(r.json()["id"], timeout=60)
    assert final["outcome"] == "completed"
    codes = [e["code"] for e in events_after(st, first)]
    assert codes.index("control_released") < codes.index("mission_completed")
    assert "pilot_lost" not in codes[:codes.index("mission_completed")]
    # once it has ended, the failsafe watches again
    deadline = time.monotonic() + 20
    while "pilot_lost" not in codes:
        assert time.monotonic() < deadline, codes
        time.sleep(0.05)
        codes = [e["code"] for e in events_after(st, first)]


def test_the_pilots_manual_input_preempts_the_mission(st, station):
    st.release_control()
    first = last_event_id(st)
    with connect(station.ws_url("pilot", name="pilot")) as ws:
        hello = json.loads(ws.recv(timeout=5))
        dash = {"X-GCS-Client": hello.get("client_secret") or hello["client_id"]}
        r = station.client.post("/api/v1/missions", headers=dash, json={
            "name": "take over", "arm": True, "steps": [{"type": "goto", "depth_m": 0.9, "duration_s": 30.0}]})
        assert r.status_code == 201
        wait(st, lambda s: s["step"] is not None and s["step"]["elapsed_s"] > 1.0)
        ws.send(json.dumps({"type": "input", "heave": 0.5}))
        final = st.wait_mission(r.json()["id"], timeout=30)
        station.client.post("/api/v1/disarm", headers=dash)
    assert final["outcome"] == "preempted"
    assert final["reason"] == "pilot manual input; hold"
    ev = [e for e in events_after(st, first) if e["code"] == "mission_preempted"]
    assert len(ev) == 1 and "pilot manual input" in ev[0]["message"]
    traj = st.trajectory()
    assert traj["active"] is False  # the move stopped where it was: 0.9 m was not reached
    assert st.setpoint().depth_m < 0.9


def test_a_disarm_preempts_the_mission(st):
    state = st.start_mission({"name": "disarm me", "arm": True, "steps": [{"type": "hold", "duration_s": 60}]})
    wait(st, lambda s: s["step_index"] == 0)
    st.disarm()
    final = st.wait_mission(state["id"], timeout=30)
    assert final["outcome"] == "preempted" and final["reason"] == "disarmed (api)"
    assert st.status()["armed"] is False


def test_a_failsafe_preempts_the_mission(tmp_path):
    # a battery threshold above any voltage, with surfacing as its action: armed, it acts at once
    s = StationProcess("--recordings", str(tmp_path), "--battery-min", "1000", "--battery-action", "surface",
                       time_scale=10.0, timeout=120)
    try:
        with client(s) as st:
            st.wait_until(lambda x: x.t > 2.0, timeout=30)  # the threshold's 1 s debounce has passed
            state = st.start_mission({"name": "failsafe", "arm": True, "steps": [{"type": "hold", "duration_s": 60}]})
            final = st.wait_mission(state["id"], timeout=30)
            assert final["outcome"] == "preempted"
            assert final["reason"] == "failsafe: surface"
            codes = [e["code"] for e in st.events()]
            assert codes.index("mission_started") < codes.index("mission_preempted")
            assert st.status()["failsafe"]["surfacing"] is True
    finally:
        s.stop()


def test_a_bad_file_is_refused_whole_naming_step_and_field(st, station):
    before = len(st.events())
    bad = {"name": "bad", "arm": True, "steps": [
        {"type": "goto", "depth_m": 0.5},
        {"type": "goto", "depth_m": 500.0},
        {"type": "gains", "yaw": {**PAPER_CASE2.yaw.to_json(), "mu_p": 1.5}},
        {"type": "hold", "duration_s": 10, "timeout_s": 5}]}
    r = station.client.post("/api/v1/missions", json=bad)
    assert r.status_code == 422
    detail = r.json()["detail"]
    assert [d["field"] for d in detail] == ["steps[1].depth_m", "steps[2].yaw.mu_p", "steps[3].timeout_s"]
    assert [d["value"] for d in detail] == [500.0, 1.5, 5.0]
    assert detail[0]["msg"] == ("step 2 (goto): steps[1].depth_m: depth_m = 500.0 is outside the allowed "
                                "range [0.0, 1.1] m: below the floor at 1.2 m (targets stay 0.1 m above it)")
    assert "[0, 1]" in detail[1]["msg"]
    # nothing moved: not armed, no mission started
    cur = st.missions()["current"]
    assert st.status()["armed"] is False and (cur is None or cur["name"] != "bad")
    assert [e["code"] for e in st.events()[before:] if e["code"].startswith("mission")] == []
    # types: a missing field and an unknown step type, each named
    r = station.client.post("/api/v1/missions", json={"name": "x", "steps": [{"type": "hold"}, {"type": "spin"}]})
    assert [d["field"] for d in r.json()["detail"]] == ["steps[0].duration_s", "steps[1]"]
    assert "type must be one of goto, trajectory" in r.json()["detail"][1]["msg"]
    # YAML text is read as written; a file that is not YAML is refused naming the file
    r = station.client.post("/api/v1/missions/check", content="name: y\nsteps:\n  - {type: hold, duration_s: 1}\n",
                            headers={"Content-Type": "application/yaml"})
    assert r.status_code == 200 and r.json()["steps"] == ["hold 1 s"]
    r = station.client.post("/api/v1/missions", content="name: [", headers={"Content-Type": "application/yaml"})
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == "file"
    # without arm: true a disarmed vehicle is not armed by the mission: it fails, saying why
    state = st.start_mission({"name": "no arm", "steps": [{"type": "hold", "duration_s": 1}]})
    final = st.wait_mission(state["id"], timeout=30)
    assert final["outcome"] == "failed" and "disarmed" in final["reason"]
    assert st.status()["armed"] is False


def test_one_mission_at_a_time_and_only_for_the_pilot_in_command(st, station):
    state = st.start_mission({"name": "first", "arm": True, "steps": [{"type": "hold", "duration_s": 60}]})
    r = station.client.post("/api/v1/missions", json={"name": "second", "steps": [{"type": "hold", "duration_s": 1}]})
    assert r.status_code == 409 and "'first'" in r.json()["detail"] and r.json()["mission"]["id"] == state["id"]
    st.abort_mission()
    with connect(station.ws_url("pilot", name="alice")) as a:
        hello = json.loads(a.recv(timeout=5))
        alice = {"X-GCS-Client": hello.get("client_secret") or hello["client_id"]}
        assert station.client.post("/api/v1/control/take", headers=alice).json()["you_hold"] is True
        r = station.client.post("/api/v1/missions", json={"name": "third", "steps": [
            {"type": "hold", "duration_s": 1}]})
        assert r.status_code == 409 and r.json()["holder"]["name"] == "alice"
        assert "held by alice" in r.json()["detail"]
    obs = {"Authorization": f"Bearer {station.observer_token}"}
    r = station.client.post("/api/v1/missions", headers=obs, json={"name": "o", "steps": [{"type": "hold",
                                                                                           "duration_s": 1}]})
    assert r.status_code == 403
    assert station.client.get("/api/v1/missions/nope").status_code == 404


def test_the_schema_is_served_and_the_examples_follow_it(station):
    from jsonschema import Draft202012Validator

    served = station.client.get("/api/v1/missions/schema").json()
    assert served == spec.json_schema()
    v = Draft202012Validator(served)
    for f in ("paper_scenarios.yaml", "depth_staircase.yaml", "tune_and_identify.yaml"):
        v.validate(spec.read_file(EXAMPLES / f))
    errors = list(v.iter_errors({"name": "x", "steps": [{"type": "hold", "duration_s": -1}]}))
    assert [list(e.absolute_path) for e in errors] == [["steps", 0]]  # a hold needs duration_s > 0
    assert not list(v.iter_errors({"name": "x", "steps": [{"type": "hold", "duration_s": 1}]}))
