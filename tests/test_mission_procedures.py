"""Mission steps that hand the vehicle to one of the station's procedures for a while: the
identification manoeuvre (``identify``, ``identify_stop``) and the paper's Case 2 guided tuning
(``guided_tuning``), flown by a real station on the simulator ten times faster than real time.

What the steps did is read back from the dive (``/commands``, ``/mission``, ``/telemetry``):
the commands are compared with the ones the paper's procedure prescribes (docs/tuning-station.md),
the step lengths with the manoeuvre's duration in vehicle seconds.
"""

from __future__ import annotations

import pytest

from gcs.client import Refused, StationError
from gcs.control.gains import PAPER_CASE1, PAPER_CASE2
from tests.mission_station import PERIOD_S, client, finish_dive, mission_commands, mission_messages, quiet
from tests.stations import running
from tests.waiting import wait_until

pytestmark = pytest.mark.station


@pytest.fixture(scope="module")
def station(folder):
    yield from running("--recordings", str(folder), "--initial-depth", "0.5", time_scale=10.0, timeout=120)


@pytest.fixture
def st(station):
    with client(station) as c:
        quiet(c)
        c.apply_preset("paper-case2")
        yield c
        quiet(c)


def r4(v: float) -> float:
    """Four significant figures, as the assistant rounds the gains it proposes."""
    return float(f"{v:.4g}")


def session(st) -> dict:
    """The guided-tuning session (an empty one before the station's first)."""
    try:
        return st.guided()
    except StationError as exc:
        assert exc.status == 404
        return {"state": None, "steps": []}


def by_step(msgs: list[dict]) -> dict:
    return {(m["event"], m["step"]): m for m in msgs}


def test_identify_steps_fly_the_manoeuvre_for_its_length_and_stop_it(st, folder):
    mission = {"name": "identify", "arm": True, "steps": [
        {"type": "goto", "depth_m": 0.6, "yaw_deg": 0.0},
        {"type": "identify", "axes": ["heave"], "depth_m": 0.6, "duration_s": 20, "seed": 3},
        {"type": "identify", "axes": ["yaw"], "wait": False, "duration_s": 60, "yaw_amplitude_deg": 20},
        {"type": "hold", "duration_s": 5},
        {"type": "identify_stop"},
        {"type": "hold", "duration_s": 2}]}
    state = st.start_mission(mission)
    final = st.wait_mission(state["id"], timeout=120)
    assert final["outcome"] == "completed", final
    assert st.trajectory()["active"] is False  # the 60 s yaw manoeuvre was stopped after 5 s
    dive = finish_dive(st, folder)

    cmds = mission_commands(dive)
    assert [c["command"] for c in cmds] == ["arm", "set_modes", "set_setpoint", "start_identification",
                                            "start_identification", "cancel_trajectory"]
    assert cmds[3]["args"] == {"axes": ["heave"], "depth_m": 0.6, "yaw_deg": None, "depth_amplitude_m": 0.2,
                               "yaw_amplitude_deg": 30.0, "duration_s": 20.0, "seed": 3}
    assert cmds[4]["args"]["axes"] == ["yaw"] and cmds[4]["args"]["yaw_amplitude_deg"] == 20.0
    times = {k: m["t"] for k, m in by_step(mission_messages(dive, state["id"])).items()}
    took = times["step_done", 1] - times["step_started", 1]
    assert 20.0 - 1e-6 <= took <= 20.0 + 2 * PERIOD_S + 1e-6  # the step lasts the manoeuvre
    assert times["step_done", 2] - times["step_started", 2] <= 2 * PERIOD_S + 1e-6  # wait: false goes on
    tel = [m for _, _, m in dive["messages"]["/telemetry"]]

    def during(a, b):
        return [s for s in tel if times[a] < s["t"] <= times[b]]

    heave = during(("step_started", 1), ("step_done", 1))
    depth_span = max(s["depth_ref_m"] for s in heave) - min(s["depth_ref_m"] for s in heave)
    assert 0.1 < depth_span <= 2 * 0.2 + 0.05  # moves within ± the amplitude, plus the multi-sine
    assert max(abs(s["yaw_ref_deg"]) for s in heave) < 1e-9  # heave only: the heading stays
    yaw = during(("step_started", 3), ("step_done", 3))
    assert max(abs(s["yaw_ref_deg"]) for s in yaw) > 2.0  # the yaw manoeuvre flew during the hold
    after = during(("step_done", 4), ("step_done", 5))[2:]  # once the stop has been applied
    assert len(after) >= 30 and max(s["yaw_ref_deg"] for s in after) - min(s["yaw_ref_deg"] for s in after) < 1e-9
    codes = [e["code"] for e in st.events()]
    assert codes.count("identification_started") >= 2


def test_an_identify_step_that_cannot_fit_is_refused_before_anything_moves(st, station):
    r = station.client.post("/api/v1/missions", json={"name": "deep", "arm": True, "steps": [
        {"type": "identify", "axes": ["heave"], "depth_m": 0.15},
        {"type": "identify", "depth_amplitude_m": 4.0},
        {"type": "identify", "duration_s": 10},
        {"type": "guided_tuning", "axis": "yaw", "observe_s": 600}]})
    assert r.status_code == 422
    d = r.json()["detail"]
    assert [(x["field"], x["value"]) for x in d] == [("steps[0].depth_m", 0.15), ("steps[1].depth_amplitude_m", 4.0),
                                                     ("steps[2].duration_s", 10.0), ("steps[3].observe_s", 600.0)]
    assert "[20, 7200] s" in d[2]["msg"] and "(0, 120]" in d[3]["msg"]
    assert st.status()["armed"] is False


@pytest.mark.parametrize("axis,setpoint,step,key,other", [("depth", 0.5, 0.1, "depth_m", "yaw"),
                                                          ("yaw", 0.0, 10.0, "yaw_deg", "depth")])
@pytest.mark.slow
def test_a_guided_tuning_step_follows_the_papers_case2_procedure_to_its_end(st, folder, axis, setpoint, step,
                                                                              key, other):
    mission = {"name": f"tune {axis}", "arm": True, "steps": [
        {"type": "goto", "depth_m": 0.5, "yaw_deg": 0.0},
        {"type": "wait_settled", "for_s": 1.0, "timeout_s": 60},
        {"type": "guided_tuning", "axis": axis, "setpoint": setpoint, "observe_s": 10, "timeout_s": 1500}]}
    state = st.start_mission(mission)
    final = st.wait_mission(state["id"], timeout=300)
    assert final["outcome"] == "completed", final
    dive = finish_dive(st, folder)
    sets = [c for c in mission_commands(dive) if c["command"] in ("set_gains", "set_setpoint")][1:]
    gains = [c["args"][axis] for c in sets if c["command"] == "set_gains"]
    targets = [c["args"][key] for c in sets if c["command"] == "set_setpoint"]
    assert all(c["args"][other] is None for c in sets if c["command"] == "set_gains")  # one axis only
    experiments, kept = gains[:-1], gains[-1]
    # the session first holds the set-point, then steps away by one step and back, once per experiment
    assert targets == [setpoint] + [setpoint + step if k % 2 == 0 else setpoint
                                    for k in range(len(experiments))] + [setpoint]
    p = getattr(PAPER_CASE2, axis)
    # phase 1: b_p from a quarter of the paper's, x1.3 each time; mu_p = 0, no derivative action
    raise_bp = [g for g in experiments if g["b_d"] == 1e-3]
    assert raise_bp[0] == {"b_p": p.b_p / 4, "d_p": p.d_p, "mu_p": 0.0, "b_d": 1e-3, "d_d": p.d_d, "mu_d": 0.0,
                           "k_i": 0.0, "i_limit": 0.0}
    for a, b in zip(raise_bp, raise_bp[1:], strict=False):
        assert b["b_p"] == r4(a["b_p"] * 1.3)
    # phase 2: b_p kept, b_d from a tenth of it, x1.5 each time, mu_d still 0
    b_p = raise_bp[-1]["b_p"]
    raise_bd = [g for g in experiments if g["b_d"] != 1e-3 and g["mu_d"] == 0.0]
    assert raise_bd and raise_bd[0]["b_d"] == r4(0.1 * b_p) and all(g["b_p"] == b_p for g in raise_bd)
    for a, b in zip(raise_bd, raise_bd[1:], strict=False):
        assert b["b_d"] == r4(a["b_d"] * 1.5)
    # phase 3: mu_d = 0.2 and mu_p in 0, 0.05, 0.1, 0.15 (mu_p < mu_d), b_p and b_d kept
    mu = [g for g in experiments if g["mu_d"] == 0.2]
    assert experiments == raise_bp + raise_bd + mu  # in that order
    assert [g["mu_p"] for g in mu] == [0.0, 0.05, 0.1, 0.15]
    assert all(g["b_p"] == b_p and g["b_d"] == raise_bd[-1]["b_d"] for g in mu)
    # kept: the mu_p experiment with the lowest step-response ISTSE of those that did not keep oscillating
    flown = st.guided()["steps"][-4:]
    calm = [s for s in flown if not s["oscillation"]["sustained"]] or flown
    assert kept == min(calm, key=lambda s: s["istse"])["gains"]
    assert st.gains()[axis].model_dump() == kept
    done = by_step(mission_messages(dive, state["id"]))["step_done", 2]
    assert done["result"]["experiments"] == len(experiments) and done["result"]["gains"] == kept
    assert done["result"]["istse"] == [s["istse"] for s in st.guided()["steps"]]
    events = [e for e in st.events() if e["code"] == "guided_tuning"]
    assert sum(1 for e in events if " step " in e["message"]) >= len(experiments)
    assert st.gains()[other].b_p == getattr(PAPER_CASE2, other).b_p  # the other axis untouched


def test_a_guided_step_pauses_between_experiments_and_keep_false_restores_the_gains(st, folder):
    before = st.gains()["depth"].model_dump()
    mission = {"name": "try and undo", "arm": True, "steps": [
        {"type": "goto", "depth_m": 0.5, "yaw_deg": 0.0},
        {"type": "guided_tuning", "axis": "depth", "setpoint": 0.5, "observe_s": 8, "max_experiments": 3,
         "keep": False}]}
    state = st.start_mission(mission)
    wait_until(lambda: (g := session(st))["state"] == "running" and g["steps"] == [], "the first experiment")
    t_asked = st.latest().t
    st.pause_mission(state["id"])  # asked during the experiment: carried out once it has ended
    paused = wait_until(lambda: (m := st.mission(state["id"]))["state"] == "paused" and m, "the pause")
    g = st.guided()
    assert g["state"] == "ready" and len(g["steps"]) == 1
    assert g["steps"][0]["t_end"] >= t_asked  # the experiment ran its course
    t_paused = st.latest().t
    wait_until(lambda: st.latest().t > t_paused + 12.0, "12 vehicle seconds of pause")
    assert len(st.guided()["steps"]) == 1 and st.guided()["state"] == "ready"  # nothing new while paused
    frozen = paused["step"]["elapsed_s"]
    assert st.mission(state["id"])["step"]["elapsed_s"] == frozen
    st.resume_mission(state["id"])
    final = st.wait_mission(state["id"], timeout=120)
    assert final["outcome"] == "completed", final
    assert st.gains()["depth"].model_dump() == before  # keep: false
    dive = finish_dive(st, folder)
    msgs = mission_messages(dive, state["id"])
    done = by_step(msgs)["step_done", 1]["result"]
    assert done["experiments"] == 3 and done["kept"] is False and done["gains"] == before
    # the tuned gains: the last of the three experiments flown safely
    tuned = st.guided()["steps"][-1]["gains"]
    assert done["tuned"] == tuned and tuned["b_p"] == r4(r4(PAPER_CASE2.depth.b_p / 4 * 1.3) * 1.3)
    ev = [m["event"] for m in msgs]
    assert ev.index("paused") < ev.index("resumed") < ev.index("completed")
    cmds = mission_commands(dive)
    assert cmds[-1]["command"] == "set_gains" and cmds[-1]["args"]["depth"] == before


def test_aborting_a_mission_mid_experiment_puts_back_the_gains_before_the_session(st, folder):
    st.apply_preset("paper-case1")
    before = PAPER_CASE1.depth.to_json()
    state = st.start_mission({"name": "abort tuning", "arm": True, "steps": [
        {"type": "goto", "depth_m": 0.5, "yaw_deg": 0.0},
        {"type": "guided_tuning", "axis": "depth", "setpoint": 0.5, "observe_s": 120}]})
    # an experiment running: its gains fly
    wait_until(lambda: session(st)["state"] == "running" and st.gains()["depth"].model_dump() != before,
               "an experiment flying its gains")
    aborted = st.abort_mission(state["id"])
    assert aborted["outcome"] == "aborted" and aborted["reason"] == "aborted by a pilot; hold"
    assert st.guided()["state"] == "aborted" and st.guided()["steps"] == []
    assert st.gains()["depth"].model_dump() == before
    dive = finish_dive(st, folder)
    cmds = mission_commands(dive)
    assert [c["command"] for c in cmds[-4:]] == ["set_gains", "set_setpoint", "set_gains", "hold"]
    assert cmds[-2]["args"]["depth"] == before  # gains back, then the abort's hold
    # at once, in vehicle time: long before the 120 s experiment (12 s here) would have ended
    started, ended = cmds[-3]["t"], by_step(mission_messages(dive, state["id"]))["aborted", 1]["t"]
    assert 0.0 <= ended - started < 60.0


def test_a_mission_is_checked_against_the_model_the_station_flies(st):
    """A lighter, less damped heave model moves the multi-sine further for the same force, so
    the deepest working depth an identify step may ask for is shallower on it than on the
    vehicle file. A depth between the two is accepted on the file's model and refused while the
    overlay is in use."""
    from gcs.flight.core import StationCore
    from gcs.identify import manoeuvre as mv
    from gcs.identify.command import axis_models, depth_limit, use_overlay
    from sim.vehicle import load_vehicle

    overlay = {"overlay": {"base": "l2rov"},
               "heave": {"linear_damping": {"value": 30.0}, "inertia": {"value": 60.0}}}
    vehicle = load_vehicle("l2rov")

    def deepest(ov) -> float:
        core = StationCore(vehicle)
        if ov is not None:
            use_overlay(core, vehicle, ov)
        heave, _ = axis_models(core)
        return depth_limit(core.max_depth_m, True) - 0.2 - float(mv.sine_amplitudes(heave).sum())

    on_file, on_overlay = deepest(None), deepest(overlay)
    assert on_file - on_overlay > 0.005  # the overlay's reach is measurably longer
    depth = round((on_file + on_overlay) / 2.0, 4)
    mission = {"name": "edge", "steps": [{"type": "identify", "axes": ["heave"], "depth_m": depth,
                                          "depth_amplitude_m": 0.2, "duration_s": 20}]}
    assert st.check_mission(mission)["ok"] is True
    st.set_model(overlay)
    try:
        with pytest.raises(Refused) as err:
            st.check_mission(mission)
        assert err.value.field == "steps[0].depth_m" and err.value.value == depth
    finally:
        st.reset_model()
    assert st.check_mission(mission)["ok"] is True
