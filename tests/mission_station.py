"""Helpers of the mission, client and example tests: a station to fly on, and reading what it recorded."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path

from gcs.client import Station
from tests.recording_files import read_dive

PERIOD_S = 1 / 20  # the stations here run at the default 20 Hz


def client(station, **kw) -> Station:
    return Station(station.url, station.token, **kw)


def finish_dive(st: Station, folder: Path) -> dict:
    """Disarm (ending the dive) and read its file back once the recorder has completed it."""
    rid = st.status()["recording"]["active"]
    if rid is None:  # the mission disarmed: its dive is the newest complete one
        rid = st.recordings()[0]["id"]
    st.disarm()
    for _ in range(200):
        if st.recording(rid)["complete"]:
            break
        time.sleep(0.05)
    dive = read_dive(folder / f"{rid}.mcap")
    dive["id"] = rid
    return dive


def mission_messages(dive: dict, mission_id: str | None = None) -> list[dict]:
    return [m for _, _, m in dive["messages"].get("/mission", [])
            if mission_id is None or m["mission_id"] == mission_id]


def mission_commands(dive: dict) -> list[dict]:
    return [m for _, _, m in dive["messages"]["/commands"] if m.get("source") == "mission"]


def quiet(st: Station) -> None:
    """No mission flying, disarmed: the state every test starts from."""
    cur = st.missions()["current"]
    if cur is not None and cur["active"]:
        st.abort_mission(cur["id"])
    st.disarm()


def quiet_client(station) -> Iterator[Station]:
    """A fixture's body (``yield from quiet_client(station)``): a client of the station, with no
    mission flying and the vehicle disarmed before the test and after it."""
    with client(station) as c:
        quiet(c)
        yield c
        quiet(c)
