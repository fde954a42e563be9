"""Shared fixtures."""

from __future__ import annotations

import os

import pytest

from sim.vehicle import load_vehicle


@pytest.fixture(scope="session")
def l2rov():
    return load_vehicle("l2rov")


@pytest.fixture(scope="session", autouse=True)
def _recordings_out_of_the_users_data(tmp_path_factory):
    """`gcs run` records every armed period into the user's data directory by default; point
    that (XDG_DATA_HOME, inherited by the stations the tests start) at a temporary folder."""
    old = os.environ.get("XDG_DATA_HOME")
    os.environ["XDG_DATA_HOME"] = str(tmp_path_factory.mktemp("xdg-data"))
    yield
    if old is None:
        os.environ.pop("XDG_DATA_HOME", None)
    else:
        os.environ["XDG_DATA_HOME"] = old
