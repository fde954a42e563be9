"""Shared fixtures: vehicles, free ports."""

from __future__ import annotations

import socket

import pytest

from sim.vehicle import load_vehicle


@pytest.fixture(scope="session")
def l2rov():
    return load_vehicle("l2rov")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]
