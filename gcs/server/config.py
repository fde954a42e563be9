"""How a station is set up: one typed object built by the command line and taken by the server.

:class:`StationConfig` is everything ``gcs run`` (or ``gcs replay``, or a test) decides before
the station starts. The server process builds its side from it, and sends the flight part
(:meth:`StationConfig.flight_part`, plain values) to the control process, which builds the same
:class:`gcs.flight.flight.Flight` from it with :func:`gcs.flight.build.build_flight`: the two
processes cannot disagree about the vehicle or the rate.
"""

from __future__ import annotations

import dataclasses
import math
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from gcs.flight.failsafe.config import FailsafeConfig
from gcs.flight.loop import RATE_RANGE_HZ
from sim.errors import RangeError


@dataclass(frozen=True)
class StationConfig:
    vehicle: str = "l2rov"  # preset name or vehicle file
    link: str = "sim"  # "sim", "serial:PATH[?baud=N]" or "mavlink:URL"
    rate_hz: float = 20.0
    time_scale: float = 1.0
    seed: int = 0
    initial_depth_m: float = 0.0
    failsafe: FailsafeConfig = field(default_factory=FailsafeConfig)
    host: str = "127.0.0.1"
    port: int = 8000
    viser_port: int = 8080
    view: bool = True
    #: the Foxglove port on ``host`` (gcs/server/foxglove); None: no Foxglove (`gcs run`'s default
    #: is 8765, Foxglove's own; a station built in code serves none unless asked)
    foxglove_port: int | None = None
    #: dive recordings folder (None: nothing is recorded, as in ``gcs replay``)
    recordings: Path | None = None
    #: ``gcs replay FILE``: the one dive shown, no live mode
    replay_file: Path | None = None
    #: run the control loop inside the server process (debugging, and the baseline of
    #: ``gcs bench loop``) instead of a control process of its own
    single_process: bool = False
    #: where the control process listens for its server (None: a path derived from the port)
    control_socket: Path | None = None
    #: a control process left without any server this long disarms and exits
    orphan_timeout_s: float = 30.0
    #: the gains the station starts with (GainSet JSON, e.g. a `gcs tune` gain file); None: Table 4
    gains: dict | None = None
    #: the one address whose X-Forwarded-For is believed (a TLS proxy); None: the header is ignored
    trusted_proxy: str | None = None
    #: a client's request headers (and, three times this, its body) must arrive within this
    client_timeout_s: float = 10.0
    #: vehicle overlay file (gcs identify --out): the controller's nominal model
    model: str | None = None

    def __post_init__(self):
        lo, hi = RATE_RANGE_HZ
        if isinstance(self.rate_hz, bool) or not math.isfinite(self.rate_hz) or not lo <= self.rate_hz <= hi:
            raise RangeError("rate", self.rate_hz, f"[{lo:g}, {hi:g}] Hz")
        if not math.isfinite(self.time_scale) or not 0.01 <= self.time_scale <= 1000.0:
            raise RangeError("time_scale", self.time_scale, "[0.01, 1000]")
        if self.link != "sim" and self.time_scale != 1.0:
            raise RangeError("time_scale", self.time_scale,
                             "1 (only the simulator can run faster than real time)")
        if not math.isfinite(self.orphan_timeout_s) or not 0.0 < self.orphan_timeout_s <= 86_400.0:
            raise RangeError("orphan_timeout_s", self.orphan_timeout_s, "(0, 86400] s")
        if not math.isfinite(self.client_timeout_s) or not 0.1 <= self.client_timeout_s <= 600.0:
            raise RangeError("client_timeout_s", self.client_timeout_s, "[0.1, 600] s")

        if self.gains is not None:
            from gcs.control.gains import load_gains

            load_gains(self.gains)  # refused here, with its field, rather than in the control process
        if self.model is not None:
            from sim.overlay import apply_overlay, load_overlay
            from sim.vehicle import load_vehicle

            apply_overlay(load_vehicle(self.vehicle), load_overlay(self.model))  # refused here, by name

    def replace(self, **changes) -> StationConfig:
        return dataclasses.replace(self, **changes)

    def socket_path(self) -> Path:
        """The control process's socket: given, or one per dashboard port in a folder of this
        user's (``$XDG_RUNTIME_DIR``, else the temporary directory)."""
        if self.control_socket is not None:
            return Path(self.control_socket)
        base = os.environ.get("XDG_RUNTIME_DIR") or tempfile.gettempdir()
        return Path(base) / f"l2rov-gcs-{os.getuid()}" / f"control-{self.port}.sock"

    def flight_part(self) -> dict:
        """What the control process needs (plain values: it crosses a process boundary)."""
        return {"vehicle": self.vehicle, "link": self.link, "rate_hz": self.rate_hz,
                "time_scale": self.time_scale, "seed": self.seed,
                "initial_depth_m": self.initial_depth_m, "failsafe": self.failsafe.to_json(),
                "orphan_timeout_s": self.orphan_timeout_s, "gains": self.gains, "model": self._model_overlay()}

    def _model_overlay(self) -> dict | None:
        from sim.overlay import load_overlay

        return None if self.model is None else load_overlay(self.model)
