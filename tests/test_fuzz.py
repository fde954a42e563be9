"""An OpenAPI-driven fuzz run over every endpoint of the real server: no 5xx, no undocumented
response. Schemathesis generates the requests from /openapi.json (with the pilot token)."""

import shutil
import subprocess
import sys
from pathlib import Path

from gcs.bench.launch import StationProcess


def test_schemathesis_finds_no_server_error_and_no_undocumented_status(tmp_path):
    st = shutil.which("schemathesis") or str(Path(sys.executable).parent / "schemathesis")
    s = StationProcess(time_scale=5.0)
    try:
        out = subprocess.run(
            [st, "run", f"{s.url}/openapi.json", "-H", f"Authorization: Bearer {s.token}",
             "-c", "not_a_server_error,status_code_conformance", "--max-examples", "15", "-w", "1",
             "--phases", "examples,coverage,fuzzing", "--seed", "1", "--no-color"],
            capture_output=True, text=True, timeout=600, cwd=tmp_path,
        )
        health = s.client.get("/api/v1/health").status_code
    finally:
        s.stop()
    assert out.returncode == 0, out.stdout[-4000:] + out.stderr[-2000:]
    assert "passed" in out.stdout and "Selected: " in out.stdout
    assert health == 200
