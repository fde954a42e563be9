"""The import contracts (pyproject.toml, `lint-imports`) hold for the tree, and break when a
forbidden import is added: each is tried in a scratch copy of the packages."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
LINT = Path(sys.executable).with_name("lint-imports")


def lint(where: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(where)}
    return subprocess.run([str(LINT), "--no-cache", "--config", str(where / "pyproject.toml")], cwd=where,
                          env=env, capture_output=True, text=True, timeout=120)


def scratch(tmp_path: Path) -> Path:
    for name in ("gcs", "sim"):
        shutil.copytree(ROOT / name, tmp_path / name, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path)
    return tmp_path


def test_the_tree_keeps_every_contract(tmp_path):
    r = lint(scratch(tmp_path))
    assert r.returncode == 0, r.stdout + r.stderr
    assert "4 kept, 0 broken" in r.stdout


FLIGHT = "the flight (control process) never imports the server"


@pytest.mark.parametrize("file, line, broken", [
    ("sim/dynamics.py", "import gcs.shared.units", "the simulator knows nothing of the station"),
    ("gcs/flight/core.py", "from gcs.server.station import Station", FLIGHT),
    ("gcs/flight/failsafe/monitor.py", "import fastapi", FLIGHT),
    ("gcs/control/laws.py", "import gcs.recording.writer", FLIGHT),
    ("gcs/shared/bus.py", "import gcs.server.hub", "what both processes share imports neither"),
    ("gcs/link/sim_link.py", "from gcs.flight.commands import Arm", "the vehicle links never import the command layer"),
])
def test_a_forbidden_import_breaks_its_contract(tmp_path, file, line, broken):
    where = scratch(tmp_path)
    path = where / file
    path.write_text(path.read_text() + f"\n\ndef _forbidden():\n    {line}  # noqa\n")
    r = lint(where)
    assert r.returncode != 0
    assert f"{broken}" in r.stdout and "BROKEN" in r.stdout, r.stdout
