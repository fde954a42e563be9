"""An OpenAPI-driven fuzz run over every endpoint of the real server: no 5xx, no undocumented
response. Schemathesis generates the requests from /openapi.json (with the pilot token), half of
its bodies carrying a hostile value (tests/fuzz_hooks.py); what it cannot send (numbers JSON has
no form for, bytes that are not UTF-8, a header twice) is sent to every operation by hand."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from gcs.offline.bench.launch import ROOT, StationProcess
from tests.fuzz_hooks import HOSTILE_YAML
from tests.stations import running

pytestmark = pytest.mark.station


@pytest.mark.slow
def test_schemathesis_finds_no_server_error_and_no_undocumented_status(tmp_path):
    st = shutil.which("schemathesis") or str(Path(sys.executable).parent / "schemathesis")
    s = StationProcess(time_scale=5.0)
    env = {**os.environ, "SCHEMATHESIS_HOOKS": "tests.fuzz_hooks",
           "PYTHONPATH": os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p)}
    try:
        out = subprocess.run(
            [st, "run", f"{s.url}/openapi.json", "-H", f"Authorization: Bearer {s.token}",
             "-c", "not_a_server_error,status_code_conformance", "--max-examples", "15", "-w", "1",
             "--phases", "examples,coverage,fuzzing", "--seed", "1", "--no-color",
             # the first tuning simulation starts the worker process (seconds on a busy machine):
             # this run checks statuses, not speed
             "--request-timeout", "60"],
            capture_output=True, text=True, timeout=600, cwd=tmp_path, env=env,
        )
        health = s.client.get("/api/v1/health").status_code
    finally:
        s.stop()
    assert out.returncode == 0, out.stdout[-4000:] + out.stderr[-2000:]
    assert "passed" in out.stdout and "Selected: " in out.stdout
    assert health == 200


# --- what schemathesis cannot send ---------------------------------------------------------------

@pytest.fixture(scope="module")
def station():
    yield from running(time_scale=10.0)


def operations(station, with_body: bool):
    """(method, path) of every operation under /api/ but the open health check, path parameters
    filled with a plain word (the gate answers before any route is chosen)."""
    spec = station.client.get("/openapi.json").json()
    out = []
    for path, item in spec["paths"].items():
        if not path.startswith("/api/") or path == "/api/v1/health":
            continue
        for method, op in item.items():
            if with_body and "requestBody" not in op:
                continue
            filled = path
            for p in op.get("parameters", ()):
                if p["in"] == "path":
                    filled = filled.replace("{" + p["name"] + "}", "x")
            out.append((method.upper(), filled))
    assert len(out) > (10 if with_body else 40)
    return out


#: bodies no JSON encoder writes, each with the field its refusal names and words of its reason
RAW_BODIES = [
    (b'{"x": NaN}', "x", "only finite numbers"),
    (b'{"x": {"y": [1, -Infinity]}}', "x.y[1]", "only finite numbers"),
    (b'{"x": 1e400}', "x", "only finite numbers"),
    (b'{"x": "\\ud800"}', "x", "lone UTF-16 surrogate"),
    (b'{"\\udc00": 1}', "\\udc00", "lone UTF-16 surrogate"),
    (b'{"x": "caf\xe9"}', "body", "not valid UTF-8: byte 10 (0xe9)"),
]


def test_every_body_refuses_what_json_cannot_carry_by_name(station):
    c = station.client
    before = c.get("/api/v1/status").json()
    for method, path in operations(station, with_body=True):
        for body, field, words in RAW_BODIES:
            r = c.request(method, path, content=body, headers={"content-type": "application/json"})
            assert r.status_code == 422, (method, path, body, r.text)
            (item,) = r.json()["detail"]
            assert item["field"] == field and words in item["msg"], (method, path, item)
    after = c.get("/api/v1/status").json()
    assert after["armed"] is False and after["loop"]["ticks"] > before["loop"]["ticks"]


def test_every_operation_refuses_a_second_x_gcs_client_header(station):
    c = station.client
    for method, path in operations(station, with_body=False):
        r = c.request(method, path, headers=[("X-GCS-Client", "one"), ("X-GCS-Client", "two")])
        assert r.status_code == 400, (method, path, r.text)
        if method == "HEAD":
            continue
        assert r.json() == {"detail": [{"field": "X-GCS-Client", "value": "2 headers", "msg":
                                        "X-GCS-Client was sent 2 times: send it once (this dashboard's "
                                        "client_secret) or not at all"}]}


@pytest.mark.parametrize("text", HOSTILE_YAML, ids=range(len(HOSTILE_YAML)))
def test_hostile_yaml_missions_are_refused_and_none_starts(station, text):
    c = station.client
    for path in ("/api/v1/missions/check", "/api/v1/missions"):
        r = c.post(path, content=text.encode(), headers={"content-type": "application/yaml"})
        assert r.status_code == 422, (path, r.text)
        assert json.loads(r.text)["detail"][0]["field"].startswith(("steps[0].", "file"))
    assert c.get("/api/v1/missions").json() == {"current": None, "history": []}
