"""The station flying the virtual ArduSub at the firmware's defaults, as a BlueROV2 owner has it:
behind a router, with another ground station beside it, or behind MAVProxy.

Real processes over real sockets: ``gcs device --mavlink`` (the vehicle), a router that forwards
as mavlink-router does (:class:`gcs.devices.ardusub.router.Router`) or a real MAVProxy with its default
settings, ``gcs run`` (the station), and a Cockpit-like client (system 255, component 240). The
figures asserted are the ones docs/mavlink.md promises for each firmware behaviour.
"""

import time

import pytest

from tests.mavlink_rigs import MavproxyRig, RouterRig
from tests.test_serial_link import wait


def arm_and_hold(rig, depth_m=0.5, yaw_deg=0.0):
    assert (r := rig.api.post("/api/v1/arm")).status_code == 200, r.text
    wait(lambda: rig.link()["vehicle_armed"], what="the vehicle armed")
    assert (r := rig.api.put("/api/v1/modes", json={"auto_depth": True, "auto_heading": True})).status_code == 200, \
        r.text
    assert rig.api.put("/api/v1/setpoint", json={"depth_m": depth_m, "yaw_deg": yaw_deg}).status_code == 200


def watch(rig, seconds):
    """Every telemetry sample the station serves over ``seconds`` of vehicle time (polled)."""
    out, seen = [], set()
    t_end = rig.tel()["t"] + seconds
    while True:
        s = rig.tel()
        if s["seq"] not in seen:
            seen.add(s["seq"])
            out.append(s)
        if s["t"] >= t_end:
            return out
        time.sleep(0.004)


def link_losses(rig):
    return [e for e in rig.events("link_lost")]


@pytest.mark.slow
def test_at_the_firmware_defaults_the_wrench_the_vehicle_applies_is_the_one_the_station_reports():
    # What is checked is the wrench; no link loss guards that the measurement was not cut. The
    # default threshold at 50 Hz is 3 periods (60-70 ms), and the vehicle, the router (Python)
    # and the station on this machine's two cores miss that now and then (one CI run in a few:
    # "no sensor frame for 70 ms"), a pause of the machine and not the firmware's behaviour.
    # Six periods here; the link-loss failsafe at its default has tests of its own.
    rig = RouterRig("--initial-depth", "0.5", station_args=("--link-lost-periods", "6"))
    try:
        lk = rig.up()
        assert lk["authority"]["pilot_gain"] == 0.5 and lk["params"]["JS_GAIN_DEFAULT"] == 0.5
        # a fresh BlueROV2 applies half of what the station computes: auto-depth is refused, naming it
        r = rig.api.put("/api/v1/modes", json={"auto_depth": True})
        assert r.status_code == 409 and "pilot gain 0.50" in r.json()["detail"], r.text
        plan = rig.full_authority()
        assert plan["writes"] == {"JS_GAIN_DEFAULT": 1.0} and (plan["button"], plan["presses"]) == (11, 2)
        arm_and_hold(rig, 0.5)
        rig.after(6.0)
        assert rig.api.put("/api/v1/setpoint", json={"depth_m": 1.0}).status_code == 200
        samples = watch(rig, 8.0)
        heave = [abs(s["tau_heave_n"]) for s in samples]
        station_peak = max(heave)
        # the largest force the station held for two ticks in a row: the writer sends the
        # newest command, so a value one tick overwrote before it was sent (two ticks close
        # together on a loaded machine) never reaches the vehicle, as on a real link
        held_peak = max(min(a, b) for a, b in zip(heave, heave[1:], strict=False))
        assert abs(samples[-1]["depth_m"] - 1.0) < 0.05, samples[-1]["depth_m"]
        assert rig.link()["param_lists_asked"] == 0
        assert not link_losses(rig), link_losses(rig)
    finally:
        summary = rig.stop()
    assert summary["pilot_gain"] == 1.0
    vehicle_peak = summary["peak_heave_n"]
    assert vehicle_peak >= 0.8 * held_peak and vehicle_peak <= 1.25 * station_peak, (
        vehicle_peak, held_peak, station_peak)
    assert summary["received"].get("PARAM_REQUEST_LIST", 0) == 0, "no full parameter list asked for"


@pytest.mark.slow
def test_a_cockpit_joining_mid_hold_costs_at_most_one_link_loss_and_is_named():
    rig = RouterRig("--initial-depth", "0.5", "--js-gain", "1.0", cockpit_later=True)
    try:
        rig.up()
        wait(lambda: rig.link()["authority"]["pilot_gain"] == 1.0, what="gain 1 read")
        arm_and_hold(rig, 0.5)
        rig.after(5.0)
        before = rig.tel()
        losses0 = len(link_losses(rig))
        rig.join_cockpit(manual=True)  # Cockpit connects: ATTITUDE 16 Hz, SCALED_PRESSURE2 2 Hz, sticks at 10 Hz
        wait(lambda: any(a["code"] == "other_driver" for a in rig.status()["alarms"]), timeout=10,
             what="the other driver's alarm")
        samples = watch(rig, 8.0)
        st = rig.status()
        (alarm,) = [a for a in st["alarms"] if a["code"] == "other_driver"]
        assert "system 255 component 240" in alarm["message"]
        assert len(link_losses(rig)) - losses0 <= 1, link_losses(rig)
        assert max(abs(s["depth_ref_m"] - before["depth_ref_m"]) for s in samples) < 0.03
        assert st["modes"]["auto_depth"] is True, "the hold survives the other station's rates"
        measured = st["link"]["measured_streams"]
        assert measured["ATTITUDE"]["measured_hz"] == pytest.approx(50.0, rel=0.1), measured
        assert st["link"]["stream_reasserts"] >= 2  # ATTITUDE and SCALED_PRESSURE2 asked for again
        # the station refuses to arm again while the other driver is there (through the router it
        # sees its heartbeats; its MANUAL_CONTROL goes to the vehicle only)
        assert rig.api.post("/api/v1/disarm").status_code == 200
        r = rig.api.post("/api/v1/arm")
        assert r.status_code == 409 and "another driver sends GCS heartbeats" in r.json()["detail"], r.text
        assert st["link"]["param_lists_asked"] == 0
    finally:
        rig.stop()


@pytest.mark.slow
def test_through_mavproxy_with_its_default_settings_the_depth_is_held():
    """MAVProxy with its defaults downloads the parameter list when it finds the vehicle (every
    stream four times slower while it lasts: the station asks for its streams four times faster
    meanwhile) and asks for every stream group at 4 Hz every 15 s (its --streamrate 4,
    REQUEST_DATA_STREAM, which wipes the station's intervals): from 5 s into the hold the depth
    stays within 3 cm, through the download and the overrides, and once the download has ended a
    periodic override costs at most one link loss."""
    rig = MavproxyRig("--initial-depth", "0.5", "--js-gain", "1.0")
    try:
        rig.up(timeout=60)
        wait(lambda: rig.link()["authority"]["pilot_gain"] == 1.0, what="gain 1 read")
        arm_and_hold(rig, 0.5)
        rig.after(5.0)
        samples = []
        t_give_up = time.monotonic() + 60
        while "Received 880 parameters" not in rig.mavproxy_output():
            assert time.monotonic() < t_give_up, "MAVProxy's parameter download did not end"
            samples += watch(rig, 1.0)
        assert rig.link()["foreign_param_lists"] >= 1
        reasserts0, losses0 = rig.link()["stream_reasserts"], len(link_losses(rig))
        t_give_up = time.monotonic() + 20
        while rig.link()["stream_reasserts"] == reasserts0:  # MAVProxy's next 4 Hz override, asked back
            assert time.monotonic() < t_give_up, "no periodic REQUEST_DATA_STREAM from MAVProxy in 20 s"
            samples += watch(rig, 0.5)
        samples += watch(rig, 1.0)
        assert len(link_losses(rig)) - losses0 <= 1, link_losses(rig)
        assert max(abs(s["depth_m"] - 0.5) for s in samples) < 0.03
        assert rig.status()["modes"]["auto_depth"] is True
        assert rig.link()["param_lists_asked"] == 0
    finally:
        rig.stop()
