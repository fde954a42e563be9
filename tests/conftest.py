"""Shared fixtures."""

from __future__ import annotations

import pytest

from sim.vehicle import load_vehicle


@pytest.fixture(scope="session")
def l2rov():
    return load_vehicle("l2rov")
