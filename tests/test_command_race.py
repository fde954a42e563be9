"""Commands from many concurrent REST clients never race the control tick.

Eight scripts hammer modes, set-points, yaw trajectories and gains at a station whose loop runs
at 400 ticks/s (time scale 20), all of it recorded. The dive file then proves two things:

- every accepted command is in the dive's ``/commands`` channel exactly once, and each client's
  commands in the order it sent them (each waited for its answer before the next);
- every tick's telemetry is the state that the commands applied before it produce: replaying
  the recorded commands tick by tick (engaging auto-depth holds the depth measured at the
  previous tick, a set-point replaces the reference) gives exactly the recorded auto-depth
  flag and depth reference. A tick that flew on a half-applied command (auto-depth on with the
  stale reference) would break that equality.
"""

from __future__ import annotations

import random
import threading

import httpx
import pytest

from gcs.offline.bench.launch import StationProcess
from gcs.recording import schemas
from tests.recording_files import read_dive, wait_for_dives

pytestmark = pytest.mark.station

CLIENTS = 8
OPS = 40


@pytest.fixture(scope="module")
def hammered(tmp_path_factory):
    folder = tmp_path_factory.mktemp("race")
    st = StationProcess("--initial-depth", "0.5", "--recordings", str(folder), time_scale=20.0)
    try:
        c = st.client
        assert c.post("/api/v1/arm").status_code == 200
        sent: list[list[tuple[str, dict, int]]] = [[] for _ in range(CLIENTS)]

        def script(i: int) -> None:
            rnd = random.Random(i)
            with httpx.Client(base_url=st.url, timeout=10.0,
                              headers={"Authorization": f"Bearer {st.token}"}) as h:
                for k in range(OPS):
                    op = rnd.choice(("modes", "modes", "setpoint", "setpoint", "trajectory", "gains"))
                    tag = round(0.3 + i * 0.01 + k * 0.0002, 6)  # unique per request
                    if op == "modes":
                        body = {"auto_depth": rnd.random() < 0.6, "auto_heading": rnd.random() < 0.5}
                        r = h.put("/api/v1/modes", json=body)
                        sent[i].append(("set_modes", body, r.status_code))
                    elif op == "setpoint":
                        r = h.put("/api/v1/setpoint", json={"depth_m": tag})
                        sent[i].append(("set_setpoint", {"depth_m": tag, "yaw_deg": None}, r.status_code))
                    elif op == "trajectory":
                        pts = [[0.0, 0.0], [1.0, tag * 100]]
                        r = h.post("/api/v1/trajectory", json={"yaw_deg": pts})
                        sent[i].append(("set_trajectory", {"depth_m": None, "yaw_deg": pts}, r.status_code))
                    else:
                        g = {"b_p": tag * 10, "d_p": 0.1, "mu_p": 0.5, "b_d": 5.0, "d_d": 0.25, "mu_d": 0.5}
                        r = h.put("/api/v1/gains/yaw", json=g)
                        sent[i].append(("set_gains", g, r.status_code))

        threads = [threading.Thread(target=script, args=(i,)) for i in range(CLIENTS)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(120)
        assert c.post("/api/v1/disarm").status_code == 200
        rows = wait_for_dives(c, lambda rows: rows and all(r["complete"] for r in rows))
        assert len(rows) == 1
        yield sent, read_dive(folder / f"{rows[0]['id']}.mcap")
    finally:
        st.stop()


def key(name: str, args: dict):
    """What identifies one request in the recording (None: not unique, counted instead)."""
    if name == "set_setpoint":
        return ("set_setpoint", args["depth_m"])
    if name == "set_trajectory":
        return ("set_trajectory", args["yaw_deg"][-1][1])
    if name == "set_gains":
        return ("set_gains", (args.get("yaw") or args)["b_p"])
    return None


@pytest.mark.slow
def test_every_accepted_command_is_recorded_exactly_once_in_order(hammered):
    sent, dive = hammered
    recorded = [m for _, _, m in dive["messages"][schemas.COMMANDS]]
    assert recorded[0]["command"] == "arm" and recorded[-1]["command"] == "disarm"
    assert all(m["source"] == "api" for m in recorded), "no failsafe acted during the test"
    assert all(status == 200 for per in sent for _, _, status in per)
    keys = [key(m["command"], m["args"]) for m in recorded]
    for name, args, _ in (x for per in sent for x in per):
        k = key(name, args)
        if k is not None:
            assert keys.count(k) == 1, f"{k} recorded {keys.count(k)} times"
    n_modes = sum(1 for per in sent for name, _, _ in per if name == "set_modes")
    assert sum(1 for m in recorded if m["command"] == "set_modes") == n_modes
    assert len(recorded) == 2 + sum(len(per) for per in sent)
    for per in sent:  # each client's commands in its own order
        positions = [keys.index(key(n, a)) for n, a, _ in per if key(n, a) is not None]
        assert positions == sorted(positions)
    # the args are what was sent
    rec_modes = [m["args"] for m in recorded if m["command"] == "set_modes"]
    sent_modes = sorted((a["auto_depth"], a["auto_heading"]) for per in sent for n, a, _ in per if n == "set_modes")
    assert sorted((a["auto_depth"], a["auto_heading"]) for a in rec_modes) == sent_modes


def test_every_tick_flies_a_command_state_that_existed(hammered):
    _, dive = hammered
    tel = [m for _, _, m in dive["messages"][schemas.TELEMETRY]]
    cmds = [m for _, _, m in dive["messages"][schemas.COMMANDS]]
    assert len(tel) > 100
    assert [m["seq"] for m in tel] == list(range(tel[0]["seq"], tel[0]["seq"] + len(tel)))
    auto, ref = tel[0]["auto_depth"], tel[0]["depth_ref_m"]
    j = 0
    while j < len(cmds) and cmds[j]["t"] < tel[0]["t"]:
        j += 1
    engaged = changed = 0
    for prev, now in zip(tel, tel[1:], strict=False):
        while j < len(cmds) and cmds[j]["t"] <= prev["t"]:
            c = cmds[j]
            assert c["t"] == prev["t"], "applied between two ticks, stamped with the earlier one"
            a = c["args"]
            if c["command"] == "set_modes" and a["auto_depth"] is not None and a["auto_depth"] != auto:
                auto = a["auto_depth"]
                if auto:  # bumpless: hold the depth measured at the tick before
                    ref = min(max(prev["depth_m"], 0.0), 100.0)
                    engaged += 1
            elif c["command"] == "set_setpoint" and a["depth_m"] is not None:
                ref = a["depth_m"]
                changed += 1
            j += 1
        assert now["auto_depth"] == auto, f"tick {now['seq']}"
        if auto:
            assert now["depth_ref_m"] == pytest.approx(ref, abs=1e-12), f"tick {now['seq']}"
    assert engaged > 5 and changed > 20  # the check had something to bite on
