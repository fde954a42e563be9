"""Shared fixtures."""

from __future__ import annotations

import os

import pytest

from sim.vehicle import load_vehicle
from tests.stations import running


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


CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                 "--disable-background-networking", "--no-first-run"]


@pytest.fixture(scope="module")
def browser():
    """Headless Debian Chromium for a module's browser tests (Playwright downloads no browser).
    Module-scoped: Playwright's sync API keeps an event loop running while it is open, which
    would stop other modules' tests from running their own with asyncio.run()."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path="/usr/bin/chromium", args=CHROMIUM_ARGS)
        yield b
        b.close()


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """A module's recordings folder (for the dive recording, replay and dive log tests)."""
    return tmp_path_factory.mktemp("recordings")


@pytest.fixture(scope="module")
def recording_station(folder):
    """A real `gcs run` recording into ``folder``, ten times faster than real time."""
    yield from running("--recordings", str(folder), time_scale=10.0)


#: The workers' share of the suite (`--dist loadgroup`): one group runs on one worker, in order.
BROWSER_GROUP = "browser"


def pytest_collection_modifyitems(session, config, items):
    """Group the tests for the workers.

    Each module is a group of its own (its module-scoped station is started once, on one
    worker), except the modules that are all browser tests: they form one group, so that one
    Chromium draws at a time. Two headless Chromiums rendering dashboards at ten times real
    time beside each other on two cores made each of them three times slower and both flaky.
    xdist hands the groups out with the most tests first. Handing out the longest first (by
    measured time) was tried: it started the browser group, the MAVLink modules and the ArduSub
    router module together, and three workers then failed real-time tests the default order
    passes."""
    by_module: dict[str, list] = {}
    for item in items:
        by_module.setdefault(item.module.__name__, []).append(item)
    for name, its in by_module.items():
        browser = all(i.get_closest_marker("browser") is not None for i in its)
        for item in its:
            item.add_marker(pytest.mark.xdist_group(BROWSER_GROUP if browser else name))


def pytest_configure(config):
    """Compile numba's kernels once, in the process that starts the run, before any worker or
    station exists. On a clean checkout the cache is empty, and every station, tuning worker
    and test process that started in the run's first minute would compile the same kernels
    beside the others (seconds of CPU each, on two cores) until one had written the cache."""
    if hasattr(config, "workerinput"):  # a pytest-xdist worker: its controller has done it
        return
    from gcs.flight.core import warm_up as warm_flight
    from gcs.tuning.jobs import _simulate
    from sim.dynamics import warm_up as warm_sim

    warm_sim()
    warm_flight()
    _simulate("paper2", {"warm": "paper-case2"})  # the batch kernel of studies and tuning
