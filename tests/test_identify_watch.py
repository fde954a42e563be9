"""The station's account of the identification manoeuvre (gcs.identify.watch), fed by hand with
what the bus carries: the command that starts it, samples, the commands after it."""

from __future__ import annotations

import pytest

from gcs.identify.watch import ManoeuvreWatch
from gcs.shared.bus import AcceptedCommand

START = AcceptedCommand(10.0, "start_identification", {"axes": ["heave", "yaw"], "duration_s": 60.0}, "api")


def watched():
    ends = []
    w = ManoeuvreWatch(on_end=lambda run, msg: ends.append((run.outcome, msg)))
    return w, ends


def test_before_any_manoeuvre_there_is_none():
    w, ends = watched()
    w.on_tick(5.0, True)
    w.on_command(AcceptedCommand(5.0, "disarm", {}, "api"))
    assert w.view() == {"state": "none", "flying": False} and ends == []


def test_a_manoeuvre_flies_for_its_duration_then_is_completed_once():
    w, ends = watched()
    w.on_command(START)
    w.on_tick(9.95, True)  # a sample of the tick before it started changes nothing
    w.on_tick(40.0, True)
    v = w.view()
    assert (v["state"], v["flying"], v["elapsed_s"], v["ended_t"]) == ("flying", True, 30.0, None)
    assert v["message"] == "identification manoeuvre flying (heave + yaw): 30 of 60 s"
    w.on_tick(69.95, True)
    assert w.view()["state"] == "flying"
    w.on_tick(70.0, True)
    w.on_tick(70.05, False)  # the disarm after its end does not change how it ended
    w.on_command(AcceptedCommand(70.05, "disarm", {}, "api"))
    v = w.view()
    assert (v["state"], v["flying"], v["elapsed_s"], v["ended_t"]) == ("completed", False, 60.0, 70.0)
    assert v["ended_by"] is None
    assert ends == [("completed", "identification manoeuvre completed (heave + yaw, 60 s): its dive can be identified")]


def test_a_disarm_ends_it_naming_who_disarmed():
    w, ends = watched()
    w.on_command(START)
    w.on_tick(22.5, True)
    w.on_command(AcceptedCommand(22.5, "disarm", {}, "failsafe"))
    w.on_tick(22.55, False)
    v = w.view()
    assert (v["state"], v["ended_t"], v["ended_by"], v["elapsed_s"]) == ("disarmed", 22.5, "disarm from failsafe", 12.5)
    assert ends == [("disarmed", "identification manoeuvre ended after 12.5 of 60 s: disarmed (disarm from failsafe)")]
    w.on_tick(80.0, False)  # long after: still disarmed, not completed
    assert w.view()["state"] == "disarmed" and len(ends) == 1


def test_a_sample_not_armed_ends_it_when_no_command_said_so():
    w, ends = watched()
    w.on_command(START)
    w.on_tick(11.0, False)
    assert w.view()["state"] == "disarmed" and w.view()["ended_by"] == "the vehicle's own state"


@pytest.mark.parametrize("name,args", [
    ("cancel_trajectory", {}), ("set_setpoint", {"depth_m": 0.5}), ("hold", {"depth": True}),
    ("set_trajectory", {}), ("rehold", {}), ("surface", {}), ("set_modes", {"auto_heading": False}),
])
def test_a_command_that_takes_the_references_or_an_axis_away_aborts_it(name, args):
    w, ends = watched()
    w.on_command(START)
    w.on_tick(15.0, True)
    w.on_command(AcceptedCommand(15.0, name, args, "mission"))
    v = w.view()
    assert (v["state"], v["ended_by"], v["ended_t"]) == ("aborted", f"{name} from mission", 15.0)
    assert ends == [("aborted", f"identification manoeuvre aborted after 5.0 of 60 s by {name} from mission")]


def test_commands_that_leave_it_flying():
    w, ends = watched()
    w.on_command(AcceptedCommand(10.0, "start_identification", {"axes": ["heave"], "duration_s": 30.0}, "api"))
    for c in (AcceptedCommand(12.0, "set_gains", {}, "api"), AcceptedCommand(12.0, "set_pilot_input", {}, "api"),
              AcceptedCommand(12.0, "set_modes", {"auto_heading": False}, "api"),  # not an axis it flies
              AcceptedCommand(12.0, "set_modes", {"auto_depth": True}, "api")):
        w.on_command(c)
    assert w.view()["state"] == "flying" and ends == []


def test_a_new_manoeuvre_aborts_the_one_flying_and_the_control_process_lost_ends_it():
    w, ends = watched()
    w.on_command(START)
    w.on_tick(20.0, True)
    w.on_command(AcceptedCommand(20.0, "start_identification", {"axes": ["yaw"], "duration_s": 25.0}, "api"))
    assert ends[0][0] == "aborted"
    v = w.view()
    assert (v["state"], v["started_t"], v["axes"], v["duration_s"]) == ("flying", 20.0, ["yaw"], 25.0)
    w.on_tick(21.0, True)
    w.on_link({"up": False, "why": "killed"})
    v = w.view()
    assert (v["state"], v["ended_t"]) == ("lost", 21.0)
    assert v["message"] == "identification manoeuvre ended after 1.0 of 25 s: the control process was lost: killed"
