"""The control loop in its own process: it outlives its server, and its death is seen at once.

Real processes, started as a user starts them (`gcs run`), stopped by their PIDs.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from gcs.offline.bench.launch import StationProcess
from tests.waiting import wait_until

pytestmark = pytest.mark.station


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True



@pytest.mark.slow
def test_status_says_where_the_loop_runs_and_what_the_os_granted(tmp_path):
    st = StationProcess("--recordings", str(tmp_path))
    try:
        s = st.client.get("/api/v1/status").json()
        cp = s["control_process"]
        assert cp["mode"] == "process" and cp["up"] is True and cp["pid"] != st.proc.pid
        assert alive(cp["pid"])
        # root on Linux gets SCHED_FIFO; elsewhere the status says it did not, and why
        assert s["realtime"] is (cp["scheduler"] == "SCHED_FIFO")
        if not s["realtime"]:
            assert "SCHED_FIFO refused" in cp["why"]
        assert os.sched_getscheduler(cp["pid"]) == (os.SCHED_FIFO if s["realtime"] else os.SCHED_OTHER)
        # every thread of it has the same policy: no library worker thread left at normal
        # priority for a real-time tick to wait on behind the ordinary load (numpy's BLAS pool
        # was one); the threads are the loop and the watchdog
        threads = sorted(int(t) for t in os.listdir(f"/proc/{cp['pid']}/task"))
        assert len(threads) == 2, threads
        assert {os.sched_getscheduler(t) for t in threads} == {os.sched_getscheduler(cp["pid"])}
    finally:
        st.stop()
    wait_until(lambda: not alive(cp["pid"]), "the control process's exit after the server's", 10)


@pytest.mark.slow
def test_the_vehicle_flies_on_when_the_server_dies_and_a_new_server_reattaches(tmp_path):
    sock = tmp_path / "control.sock"
    args = ("--control-socket", str(sock), "--recordings", str(tmp_path / "rec"), "--initial-depth", "0.5",
            "--pilot-lost-after", "1")
    first = StationProcess(*args, time_scale=5.0)
    second = None
    try:
        c = first.client
        c.post("/api/v1/arm")
        c.put("/api/v1/modes", json={"auto_depth": True})
        c.put("/api/v1/setpoint", json={"depth_m": 0.4})
        pid = c.get("/api/v1/status").json()["control_process"]["pid"]
        t_killed = c.get("/api/v1/telemetry").json()["t"]
        first.proc.send_signal(signal.SIGKILL)  # no shutdown, no goodbye
        first.proc.wait()
        time.sleep(1.0)
        assert alive(pid), "the control process went down with its server"
        second = StationProcess(*args, time_scale=5.0)
        s = second.client.get("/api/v1/status").json()
        assert s["control_process"]["pid"] == pid and s["control_process"]["reattached"] is True
        assert s["armed"] is True and s["t"] > t_killed + 4.0  # it kept flying, 5x faster than the wall
        codes = [e["code"] for e in second.client.get("/api/v1/events").json()]
        assert "server_lost" in codes and "pilot_lost" in codes and "server_attached" in codes
        assert codes.index("server_lost") < codes.index("pilot_lost") < codes.index("server_attached")
        tel = second.client.get("/api/v1/telemetry").json()
        assert tel["auto_depth"] and tel["depth_ref_m"] == pytest.approx(0.4)  # held under the failsafe
        assert second.client.post("/api/v1/disarm").status_code == 200
    finally:
        if second is not None:
            second.stop()
        else:
            first.stop()
    wait_until(lambda: not alive(pid), "the control process's exit once the new server stopped", 10)
    # what was flown while no server was attached is in the new server's dive: it starts where
    # the dead server's (salvaged) dive ends, and has no gap, though the new server started
    # about a second of wall time (5 s of vehicle time) after the old one died
    from tests.recording_files import read_dive

    dives = sorted([m["t"] for _, _, m in read_dive(p)["messages"]["/telemetry"]]
                   for p in (tmp_path / "rec").glob("*.mcap"))
    assert len(dives) == 2
    t1, t2 = dives  # the dead server's, salvaged up to its last flush; the new server's
    assert t2[0] - t1[-1] < 2.0, (t1[-1], t2[0])
    assert np.allclose(np.diff(t2), 0.05), "every tick, flown alone or not, is in the dive"
    assert t2[0] < t_killed + 1.0 and t2[-1] > t_killed + 4.0


@pytest.mark.slow
def test_a_second_server_or_another_configuration_does_not_take_over_a_flying_vehicle(tmp_path):
    sock = tmp_path / "control.sock"
    first = StationProcess("--control-socket", str(sock), "--recordings", str(tmp_path / "rec"))
    pid = first.client.get("/api/v1/status").json()["control_process"]["pid"]

    def gcs_run(*extra):
        return subprocess.run([sys.executable, "-m", "gcs.cli", "run", "--control-socket", str(sock),
                               "--no-view", "--no-foxglove", "--port", "0", "--recordings", str(tmp_path / "rec"),
                               *extra],
                              capture_output=True, text=True, timeout=60)
    try:
        out = gcs_run()
        assert out.returncode == 2 and f"gcs run: the control process {pid} already has a server" in out.stderr
        first.proc.send_signal(signal.SIGKILL)
        first.proc.wait()
        out = gcs_run("--rate", "50")
        assert out.returncode == 2
        assert f"gcs run: a control process (pid {pid}) already flies on {sock} with another configuration" \
            in out.stderr
        assert alive(pid)
    finally:
        first.stop()
        os.kill(pid, signal.SIGTERM)  # the way to stop one that no server tells to
    wait_until(lambda: not alive(pid), "the control process's exit on SIGTERM", 10)


def test_a_control_process_killed_while_armed_is_reported_truthfully_then_replaced_disarmed(tmp_path):
    st = StationProcess("--recordings", str(tmp_path), "--initial-depth", "0.5")
    try:
        c = st.client
        assert c.post("/api/v1/arm").status_code == 200
        c.put("/api/v1/modes", json={"auto_depth": True})
        tuned = {**c.get("/api/v1/gains").json()["depth"], "b_p": 7.25}  # the pilot's live tuning
        assert c.put("/api/v1/gains/depth", json=tuned).status_code == 200
        gains = c.get("/api/v1/gains").json()
        wait_until(lambda: c.get("/api/v1/status").json()["recording"]["active"], "the dive recording")
        pid = c.get("/api/v1/status").json()["control_process"]["pid"]
        os.kill(pid, signal.SIGKILL)
        t_kill = time.monotonic()
        # until a new one flies, nothing claims to know the vehicle's state
        s = wait_until(lambda: (lambda s: s if not s["control_process"]["up"] else None)(
            c.get("/api/v1/status").json()), "the server noticing", 10)
        seen_lost = time.monotonic() - t_kill
        assert s["armed"] is None and s["link"]["ok"] is False and "control process" in s["link"]["problem"]
        alarm = next(a for a in s["alarms"] if a["code"] == "control_lost")
        assert alarm["severity"] == "critical"
        r = c.get("/api/v1/telemetry")
        assert r.status_code == 503 and "is not the vehicle's state" in r.json()["detail"]
        h = c.get("/api/v1/health")
        assert h.status_code == 503 and h.json()["ok"] is False
        assert s["recording"]["active"] is None or wait_until(
            lambda: c.get("/api/v1/status").json()["recording"]["active"] is None, "the dive closed")
        # a fresh control process, disarmed, re-armable
        s = wait_until(lambda: (lambda s: s if s["control_process"]["up"] else None)(
            c.get("/api/v1/status").json()), "the restarted control process", 20)
        flying_again = time.monotonic() - t_kill
        cp = s["control_process"]
        assert cp["pid"] != pid and alive(cp["pid"]) and not alive(pid) and cp["restarts"] == 1
        assert s["armed"] is False and not any(a["code"] == "control_lost" for a in s["alarms"])
        tel = wait_until(lambda: (lambda r: r.json() if r.status_code == 200 else None)(c.get("/api/v1/telemetry")),
                         "telemetry from the new control process")
        assert tel["armed"] is False and all(u == 0.0 for u in tel["thrust_n"])
        assert c.get("/api/v1/health").status_code == 200
        wait_until(lambda: c.get("/api/v1/gains").json() == gains, "the tuning handed to the new process", 5)
        codes = [e["code"] for e in c.get("/api/v1/events").json()]
        assert codes.index("control_lost") < codes.index("control_restarted")
        assert c.post("/api/v1/arm").status_code == 200
        print(f"kill -9 seen in {seen_lost:.2f} s, flying again in {flying_again:.2f} s")
    finally:
        st.stop()
    # the dive that was cut is complete on disk, its last event the loss
    from tests.recording_files import read_dive

    files = sorted(tmp_path.glob("*.mcap"))
    assert len(files) == 2, files  # the dive cut short, and the one armed after the restart
    first = read_dive(files[0])["messages"]
    assert [e["kind"] for _, _, e in first["/events"]][-1] == "control_lost"


@pytest.mark.slow
def test_a_control_process_left_without_any_server_disarms_and_exits(tmp_path):
    st = StationProcess("--recordings", str(tmp_path), "--orphan-timeout", "1")
    c = st.client
    c.post("/api/v1/arm")
    pid = c.get("/api/v1/status").json()["control_process"]["pid"]
    st.proc.send_signal(signal.SIGKILL)
    st.proc.wait()
    try:
        time.sleep(0.3)
        assert alive(pid), "it flies on for the orphan timeout"
        wait_until(lambda: not alive(pid), "the orphaned control process's exit", 15)
    finally:
        st.stop()
        if alive(pid):
            os.kill(pid, signal.SIGKILL)


def test_no_command_imports_anything_on_the_loops_thread():
    """Every command the server can send, unpickled and its apply-time imports done, in a fresh
    interpreter that has run the control process's start-up imports: no module is new after."""
    import pickle

    from gcs.flight import commands as cmd
    from gcs.flight.commands import SetVehicleMode, VehicleDisarmed
    from sim.vehicle import load_vehicle

    sent = pickle.dumps([cmd.Arm(), cmd.Hold(depth=True), cmd.StartIdentification(), cmd.SetModel(),
                         cmd.SetModel.over(load_vehicle("l2rov"), {"heave": {"inertia": {"value": 30.0}}}),
                         SetVehicleMode(mode="ALT_HOLD"), VehicleDisarmed()])
    child = (
        "import sys, pickle\n"
        "import gcs.flight.process as cp\n"
        "from sim.dynamics import warm_up\n"
        "warm_up(); cp.warm_imports()\n"
        "before = set(sys.modules)\n"
        "pickle.loads(sys.stdin.buffer.read())\n"
        "import gcs.link, gcs.identify.command, gcs.link.mavlink.link\n"  # what the apply()s import
        "print(sorted(set(sys.modules) - before))\n")
    r = subprocess.run([sys.executable, "-c", child], input=sent, capture_output=True, timeout=120)
    assert r.returncode == 0, r.stderr.decode()
    assert r.stdout.decode().strip() == "[]"


@pytest.mark.slow
def test_a_hung_server_is_no_pilot_for_the_flight_until_it_is_heard_again(tmp_path):
    import json

    from websockets.sync.client import connect

    st = StationProcess("--recordings", str(tmp_path), "--initial-depth", "0.5", "--pilot-lost-after", "1")
    try:
        c = st.client
        with connect(st.ws_url("pilot")) as ws:
            hello = json.loads(ws.recv(timeout=5))
            assert hello["control"]["you_hold"] is True  # a pilot, flying
            me = {"X-GCS-Client": hello["client_secret"]}
            assert c.post("/api/v1/arm", headers=me).status_code == 200
            modes = {"auto_depth": True, "auto_heading": True}
            assert c.put("/api/v1/modes", json=modes, headers=me).status_code == 200
            # the server stops (SIGSTOP: not closed, just not reading) for three seconds: one to
            # be noticed, one of no pilot before the failsafe, one under it
            st.proc.send_signal(signal.SIGSTOP)
            try:
                time.sleep(3.0)
            finally:
                st.proc.send_signal(signal.SIGCONT)
            events = wait_until(lambda: (lambda ev: ev if "server_heard" in [e["code"] for e in ev] else None)(
                c.get("/api/v1/events").json()), "the server heard again", 15)
            codes = [e["code"] for e in events]
            assert codes.index("server_silent") < codes.index("pilot_lost") < codes.index("server_heard")
            silent = next(e for e in events if e["code"] == "server_silent")
            assert silent["severity"] == "warning" and "no pilot connected" in silent["message"]
            # its pilot is still there: the failsafe lets go once the server is heard
            wait_until(lambda: "pilot_back" in [e["code"] for e in c.get("/api/v1/events").json()], "pilot back", 10)
            assert c.get("/api/v1/status").json()["armed"] is True
    finally:
        st.stop()


def test_the_first_ticks_compile_nothing():
    """The control process's start-up (its warm-ups, then its flight built) loads every compiled
    kernel the loop calls: flying the first ticks, armed and holding depth and heading, adds no
    numba signature. One compiled on the loop's thread was a 0.5 s stall on a fresh cache, a
    critical alarm on the pilot's first screen."""
    child = (
        "import asyncio, sys\n"
        "import gcs.flight.process as cp\n"
        "from sim.dynamics import warm_up\n"
        "from numba.core.registry import CPUDispatcher\n"
        "from gcs.flight import commands as cmd\n"
        "from gcs.flight.build import build_flight\n"
        "from gcs.server.config import StationConfig\n"
        "from gcs.shared.clock import SteppedClock\n"
        "warm_up(); cp.warm_imports()\n"
        "flight = build_flight(StationConfig().flight_part(), SteppedClock(), None)\n"
        "def kernels():\n"
        "    return {f'{m}.{k}': len(v.signatures) for m, mod in list(sys.modules.items())\n"
        "            if m.startswith(('gcs', 'sim')) for k, v in vars(mod).items() if isinstance(v, CPUDispatcher)}\n"
        "before = kernels()\n"
        "flight.apply_now(cmd.Arm(), source='test')\n"
        "flight.apply_now(cmd.SetModes(auto_depth=True, auto_heading=True), source='test')\n"
        "asyncio.run(flight.loop.run(max_ticks=40))\n"
        "after = kernels()\n"
        "print(len(before), sorted(k for k in after if after[k] != before.get(k, 0)))\n")
    r = subprocess.run([sys.executable, "-c", child], capture_output=True, timeout=120)
    assert r.returncode == 0, r.stderr.decode()
    n, new = r.stdout.decode().split(" ", 1)
    assert int(n) >= 10  # the kernels were found at all
    assert new.strip() == "[]"
