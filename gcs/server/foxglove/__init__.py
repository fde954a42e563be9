"""Foxglove, live: the station's data in Foxglove's WebSocket protocol (``--foxglove-port``).

* :mod:`gcs.server.foxglove.bridge`: the Foxglove SDK's server, fed from the station's bus;
* :mod:`gcs.server.foxglove.front`: the port clients reach, which checks the token and applies
  parameter sets;
* :mod:`gcs.server.foxglove.parameters`: the gains, modes and set-points as parameters.

:class:`Foxglove` starts and stops the two together. The port being taken is no reason for a
station not to fly: it says so (a warning event) and runs without Foxglove.
"""

from __future__ import annotations

import logging

from gcs.server.foxglove.bridge import FoxgloveBridge
from gcs.server.foxglove.front import FoxgloveFront

log = logging.getLogger(__name__)


class Foxglove:
    def __init__(self, station, host: str, port: int) -> None:
        self.station = station
        self.bridge = FoxgloveBridge(station)
        self.front = FoxgloveFront(station, self.bridge, host, port)
        self.problem: str | None = None

    @property
    def port(self) -> int | None:
        """The port Foxglove clients connect to, or None when it is not served."""
        return self.front.port if self.front.server is not None else None

    async def start(self) -> None:
        try:
            self.bridge.start()
            await self.front.start()
        except OSError as exc:
            self.bridge.stop()
            self.problem = f"Foxglove not served: {self.front.host}:{self.front.port} is not free ({exc.strerror})"
            self.station.record_event("foxglove_unavailable", self.problem, "warning")

    async def stop(self) -> None:
        await self.front.stop()
        self.bridge.stop()

    def describe(self) -> dict:
        return {"port": self.port, "problem": self.problem}
