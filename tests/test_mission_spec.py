"""The mission file, offline: parsing, the names of refused fields, step lengths."""

from __future__ import annotations

import pytest

from gcs.mission import spec

HOLD = {"type": "hold", "duration_s": 1.0}


def refused(doc, **kw) -> list[tuple[str, object]]:
    with pytest.raises(spec.MissionInvalid) as info:
        spec.validate(doc, **kw)
    return [(p["field"], p["value"]) for p in info.value.problems]


def test_yaml_and_json_read_the_same_mission():
    y = spec.parse_text("name: m\nsteps:\n  - {type: goto, depth_m: 0.5, duration_s: 4}\n", "m.yaml")
    j = spec.parse_text('{"name": "m", "steps": [{"type": "goto", "depth_m": 0.5, "duration_s": 4}]}', "m.json")
    assert y == j
    m = spec.validate(y)
    assert isinstance(m.steps[0], spec.GotoStep) and m.arm is False and m.finish == "hold"
    with pytest.raises(spec.MissionInvalid) as info:
        spec.parse_text('{"name": ', "m.json")
    assert info.value.problems[0]["field"] == "file" and "not valid JSON" in info.value.problems[0]["msg"]
    with pytest.raises(spec.MissionInvalid) as info:  # anchors could expand a small file enormously
        spec.parse_text("a: &x [1, 2]\nb: [*x, *x]\n", "m.yaml")
    assert "aliases (*name) are not allowed" in info.value.problems[0]["msg"]


def test_type_errors_name_the_step_and_the_nested_field():
    assert refused({"name": "m", "steps": [HOLD, {"type": "trajectory", "depth_m": [[0, 0.2], [1, "deep"]]}]}) \
        == [("steps[1].depth_m[1][1]", "deep")]
    assert refused({"name": "m", "steps": [{"type": "gains", "yaw": {"b_p": 1}}]})[0][0] == "steps[0].yaw.d_p"
    assert refused({"name": "", "steps": []}) == [("name", ""), ("steps", [])]
    assert refused({"name": "m", "steps": [HOLD], "colour": "red"}) == [("colour", "red")]
    assert refused({"name": "m", "steps": [{**HOLD, "on_timeout": "explode"}]}) == [("steps[0].on_timeout", "explode")]


def test_the_stations_own_limits_name_step_and_field():
    assert refused({"name": "m", "steps": [{"type": "goto", "depth_m": 3.0}]}, max_depth_m=2.0) \
        == [("steps[0].depth_m", 3.0)]
    assert refused({"name": "m", "steps": [{"type": "goto", "depth_m": 1.0, "duration_s": 2}]},
                   max_depth_m=0.5) == [("steps[0].depth_m[0][1]", 1.0)]
    assert refused({"name": "m", "steps": [{"type": "goto"}]}) == [("steps[0].depth_m", None)]
    assert refused({"name": "m", "steps": [{"type": "wait_settled", "depth_tol_m": None, "yaw_tol_deg": None}]}) \
        == [("steps[0].depth_tol_m", None)]
    assert refused({"name": "m", "steps": [{"type": "disturbance", "buoyancy_n": 1.0}]}, simulated=False) \
        == [("steps[0].type", "disturbance")]
    assert refused({"name": "m", "steps": [{"type": "disturbance", "damping_scale": {"yaw": -1.0}}]})[0][0] \
        .startswith("steps[0].damping_scale")
    # a timeout that could only fire: shorter than the step's own length
    assert refused({"name": "m", "steps": [{"type": "trajectory", "yaw_deg": [[0, 0], [8, 90]],
                                            "timeout_s": 5}]}) == [("steps[0].timeout_s", 5.0)]


def test_step_lengths_and_labels():
    m = spec.validate({"name": "m", "steps": [
        {"type": "goto", "depth_m": 0.5}, {"type": "goto", "yaw_deg": 90, "duration_s": 4},
        {"type": "trajectory", "depth_m": [[1, 0.3], [6, 0.4]], "yaw_deg": [[2, 10]]},
        {"type": "hold", "duration_s": 7}, {"type": "wait_settled"}, {"type": "preset", "name": "paper-case1"},
        {"type": "hold", "duration_s": 1, "label": "pause for the camera"}]})
    assert [spec.step_duration(s) for s in m.steps] == [0.0, 4.0, 6.0, 7.0, None, 0.0, 1.0]
    assert [spec.describe_step(s) for s in m.steps] == [
        "go to 0.5 m", "go to 090° in 4 s", "trajectory, 6 s", "hold 7 s", "wait settled (±0.02 m, ±2°) for 2 s",
        "preset paper-case1", "pause for the camera"]
    assert spec.goto_rows(m.steps[1]) == {"yaw_deg": [[4.0, 90.0]]}
    # headings in the dashboard's one format, whatever way they were written
    west = spec.validate({"name": "w", "steps": [{"type": "goto", "yaw_deg": -45},
                                                 {"type": "guided_tuning", "axis": "yaw", "setpoint": -90}]})
    assert [spec.describe_step(s) for s in west.steps] == ["go to 315°", "guided tuning of yaw around 270°"]


def test_procedure_steps_lengths_labels_and_refusals():
    m = spec.validate({"name": "m", "steps": [
        {"type": "identify", "axes": ["heave"], "depth_m": 0.6, "duration_s": 30},
        {"type": "identify", "wait": False, "duration_s": 60}, {"type": "identify_stop"},
        {"type": "guided_tuning", "axis": "depth", "setpoint": 0.5}, {"type": "guided_tuning", "axis": "yaw"}]})
    assert [spec.step_duration(s) for s in m.steps] == [30.0, 0.0, 0.0, None, None]
    assert [spec.describe_step(s) for s in m.steps] == [
        "identification: heave, 30 s", "identification: heave, yaw, 60 s, go on", "stop the identification",
        "guided tuning of depth around 0.5 m", "guided tuning of yaw around the present set-point"]
    assert m.steps[3].keep is True and m.steps[3].max_experiments == 40
    # the manoeuvre's reach (amplitude plus multi-sine) must fit between the surface margin and the
    # pool's floor less its margin (1.2 - 0.1 m on the simulator)
    assert refused({"name": "m", "steps": [{"type": "identify", "axes": ["heave"], "depth_m": 1.05}]}) \
        == [("steps[0].depth_m", 1.05)]
    assert refused({"name": "m", "steps": [{"type": "identify", "depth_amplitude_m": 0.6}]}) \
        == [("steps[0].depth_amplitude_m", 0.6)]  # no working depth leaves room for +-0.6 m in 0.1..1.1 m
    assert refused({"name": "m", "steps": [{"type": "identify", "axes": ["roll"]}]}) == [("steps[0].axes", ["roll"])]
    assert refused({"name": "m", "steps": [{"type": "identify", "duration_s": 30, "timeout_s": 20}]}) \
        == [("steps[0].timeout_s", 20.0)]
    # guided tuning: the assistant's own checks (d_d > d_p, the set-point three steps above the limit)
    assert refused({"name": "m", "steps": [{"type": "guided_tuning", "axis": "depth", "d_p": 0.3, "d_d": 0.2}]}) \
        == [("steps[0].d_d", 0.2)]
    assert refused({"name": "m", "steps": [{"type": "guided_tuning", "axis": "depth", "setpoint": 1.8}]},
                   max_depth_m=2.0) == [("steps[0].setpoint", 1.8)]
    assert refused({"name": "m", "steps": [{"type": "guided_tuning", "axis": "yaw", "max_experiments": 0}]}) \
        == [("steps[0].max_experiments", 0)]
