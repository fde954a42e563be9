"""What the command lines print, read as a user (or a log) reads it: `gcs mission run` against a
real station (its refusal without a token, one line per step into a log, the bar on a
terminal) and `gcs tune`'s tables parsed column by column."""

from __future__ import annotations

import itertools
import os
import pty
import queue
import re
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from tests.mission_station import quiet_client
from tests.stations import running

pytestmark = pytest.mark.station

ROOT = Path(__file__).resolve().parents[1]
GCS = [sys.executable, "-m", "gcs.cli"]

LOG_MISSION = """name: log lines
arm: true
finish: disarm
steps:
  - {type: preset, name: paper-case2}
  - {type: goto, depth_m: 0.3, duration_s: 2}
  - {type: hold, duration_s: 30, label: the held step}
  - {type: hold, duration_s: 1}
"""


@pytest.fixture(scope="module")
def station():
    yield from running("--initial-depth", "0.3", time_scale=10.0, timeout=120)


@pytest.fixture
def st(station):
    yield from quiet_client(station)


def env_without_token(**extra: str) -> dict[str, str]:
    return {**{k: v for k, v in os.environ.items() if k not in ("GCS_TOKEN", "GCS_URL")}, **extra}


def test_mission_run_without_a_token_names_the_flag_and_the_variable(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text(LOG_MISSION)
    # refused before any connection: the address is never asked
    out = subprocess.run([*GCS, "mission", "run", str(path), "--url", "http://127.0.0.1:9"], env=env_without_token(),
                         capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert out.returncode == 2
    assert out.stdout == ""
    assert out.stderr == ("gcs mission run: no token: pass --token TOKEN or set GCS_TOKEN "
                          "(gcs run prints the pilot token)\n")


def test_mission_run_into_a_log_prints_a_line_per_step_and_state(st, station, tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text(LOG_MISSION)
    proc = subprocess.Popen([*GCS, "mission", "run", str(path), "--token", station.token, "--url", station.url],
                            env=env_without_token(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=ROOT)
    lines: queue.Queue[str] = queue.Queue()
    reader = threading.Thread(target=lambda: [lines.put(line) for line in proc.stdout], daemon=True)
    reader.start()
    try:
        seen: list[str] = []

        def read_until(done) -> None:
            while not (seen and done(seen[-1])):
                seen.append(lines.get(timeout=30))

        read_until(lambda line: "3/4" in line and "the held step" in line)  # the command saw step 3
        st.pause_mission()
        read_until(lambda line: "paused" in line)  # and the pause
        st.resume_mission()
        rc = proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    reader.join(timeout=10)
    out = seen + list(lines.queue)
    mid = st.mission()["id"]
    assert rc == 0, proc.stderr.read()
    assert out == [
        f"mission 'log lines' ({mid}): 4 steps\n",
        "step 1/4  preset paper-case2\n",
        "step 2/4  go to 0.3 m in 2 s\n",
        "step 3/4  the held step\n",
        "paused at step 3/4\n",
        "running at step 3/4\n",
        "step 4/4  hold 1 s\n",
        "mission 'log lines': completed: all 4 steps done; finish: disarm\n",
    ]


def test_mission_run_on_a_terminal_redraws_one_bar(st, station, tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text("name: on a tty\narm: true\nsteps:\n  - {type: hold, duration_s: 10}\n")
    leader, follower = pty.openpty()
    proc = subprocess.Popen([*GCS, "mission", "run", str(path), "--token", station.token, "--url", station.url],
                            env=env_without_token(), stdout=follower, stderr=subprocess.PIPE, cwd=ROOT)
    os.close(follower)
    chunks = []
    try:
        while True:
            try:
                data = os.read(leader, 4096)
            except OSError:  # the command ended: its side of the terminal is closed
                break
            if not data:
                break
            chunks.append(data)
        rc = proc.wait(timeout=60)
    finally:
        os.close(leader)
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    text = b"".join(chunks).decode().replace("\r\n", "\n")  # the terminal's line ends
    assert rc == 0, text
    head, bars, outcome, end = text.split("\n")
    assert re.fullmatch(r"mission 'on a tty' \(\S+\): 1 steps", head)
    redraws = bars.split("\r")
    # one bar redrawn in place, every redraw padded to the same width, the hold's clock rising
    assert redraws[0] == "" and {len(r) for r in redraws[1:]} == {100}
    assert all(r.startswith("[") and "] 1/1  " in r for r in redraws[1:]), redraws
    clock = [float(m.group(1)) for r in redraws if (m := re.search(r"hold 10 s  ([0-9.]+)/10\.0 s", r))]
    assert len(clock) >= 3 and clock == sorted(clock) and clock[-1] == 10.0, redraws
    assert redraws[-1].startswith("[" + "#" * 24 + "] 1/1  hold 10 s  10.0/10.0 s  completed"), redraws
    assert outcome == "mission 'on a tty': completed: all 1 steps done; finish: hold" and end == ""


def cells(line: str) -> list[tuple[str, int]]:
    """A table line's cells (runs of text between two or more spaces), each with its last column."""
    return [(m.group(), m.end()) for m in re.finditer(r"\S+(?: \S+)*", line)]


def test_gcs_tune_tables_put_every_value_under_its_header():
    out = subprocess.run([*GCS, "tune", "--axes", "depth,yaw", "--law", "case1", "--trials", "4", "--batch", "4"],
                         capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    tables = {}
    for i, line in enumerate(lines):
        if not line.startswith(" ") and i + 1 < len(lines) and lines[i + 1].startswith("  "):
            rows = []
            for row in lines[i + 1:]:
                if not row.startswith("  "):
                    break
                rows.append(row)
            tables[cells(line)[0][0]] = (line, rows)
    assert list(tables) == ["depth gains", "yaw gains", "depth (mean over vehicles)", "yaw (mean over vehicles)"]
    parsed = {}
    for title, (header, rows) in tables.items():
        head = cells(header)
        for a, b in itertools.pairwise(head):  # two spaces at least between neighbouring headers
            assert header[a[1]:a[1] + 2] == "  " and b[1] - len(b[0]) >= a[1] + 2, (title, header)
        parsed[title] = {}
        for row in rows:
            got = cells(row)
            assert len(got) == len(head), (title, row)
            assert [end for _, end in got[1:]] == [end for _, end in head[1:]], (title, header, row)  # right-aligned
            parsed[title][got[0][0]] = {h: float(v) for (h, _), (v, _) in zip(head[1:], got[1:], strict=True)}
    gains = ["b_p", "d_p", "mu_p", "b_d", "d_d", "mu_d"]
    metrics = ["rmse", "istse", "int", "ss_err", "time_saturated_s"]
    assert [h for h, _ in cells(tables["depth gains"][0])[1:]] == gains
    assert [h for h, _ in cells(tables["yaw (mean over vehicles)"][0])[1:]] == metrics
    inf = float("inf")
    # the paper's Table 3 (case 1, linear PD: d = inf, mu = 1) and Table 4 (case 2)
    assert parsed["depth gains"]["paper-case1 (Table 3)"] == dict(zip(gains, [70, inf, 1, 5, inf, 1], strict=True))
    assert parsed["yaw gains"]["paper-case1 (Table 3)"] == dict(zip(gains, [11, inf, 1, 1.5, inf, 1], strict=True))
    assert parsed["depth gains"]["paper-case2 (Table 4)"] == dict(zip(gains, [20, 0.05, 0.1, 13, 0.25, 0.2],
                                                                      strict=True))
    for axis in ("depth", "yaw"):
        table = parsed[f"{axis} (mean over vehicles)"]
        assert list(table) == ["tuned", "paper-case1", "paper-case2"]
        assert all(v >= 0 for row in table.values() for v in row.values())
