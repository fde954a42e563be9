"""The live Foxglove bridge: the station's bus served in Foxglove's WebSocket protocol by the
Foxglove SDK, on a loopback port of its own that only the station's front
(:mod:`gcs.server.foxglove.front`) reaches from outside.

What it serves, all taken from the station's bus in the server process (never from the loop):

* every channel a dive records, with the dive's JSON schemas (:mod:`gcs.recording.schemas`):
  ``/telemetry`` (what the dashboards are shown: live, or the dive a replay shows), and, from
  :func:`gcs.recording.attach.subscribe_channels`, ``/commands``, ``/gains``, ``/disturbance``,
  ``/model``, ``/events``, ``/alarms``, ``/mission``;
* the scene in Foxglove's well-known types (:mod:`gcs.scene.foxglove`): ``/tf`` (FrameTransforms at
  every sample), ``/scene`` (SceneUpdate, at most SCENE_RATE_HZ a second of the station's clock,
  the pool in it every POOL_PERIOD_S),
  ``/log`` (each event as a Log line);
* the gains, modes and set-points as parameters (:mod:`gcs.server.foxglove.parameters`), their
  updates published as they change.

A message is built only for a channel somebody is subscribed to (``has_sinks``), so a bridge
nobody watches costs a test per sample. The SDK's own server threads send; nothing here waits on
a client. Set requests that reach the SDK itself (a local process on the loopback port, past the
front) are refused: only the front, which knows the caller's token, applies them.
"""

from __future__ import annotations

import json
import logging
import time
from typing import Any

import foxglove
from foxglove.channels import FrameTransformsChannel, LogChannel, SceneUpdateChannel
from foxglove.websocket import Capability, Client, Parameter, ServerListener, StatusLevel

from gcs.recording import schemas
from gcs.recording.attach import subscribe_channels
from gcs.scene import foxglove as scene
from gcs.scene.geometry import ViewGeometry
from gcs.server.foxglove import parameters
from gcs.shared import bus

log = logging.getLogger(__name__)

#: The scene's rate: it changes with the thrust, which a viewer follows at this rate well enough,
#: and each message is a few kilobytes.
SCENE_RATE_HZ = 10.0
#: How often the parameters are compared with the station's state for changes no command made
#: (a failsafe switching the auto modes).
PARAMETER_POLL_S = 0.5
#: A Foxglove client that falls this many messages behind loses the oldest.
BACKLOG = 256


class _Listener(ServerListener):
    """The SDK's callbacks (on its threads): reads from the bridge's snapshot, never the station."""

    def __init__(self, bridge: FoxgloveBridge):
        self.bridge = bridge

    def on_get_parameters(self, client: Client, param_names: list[str], request_id: str | None = None):
        return self.bridge.parameter_list(param_names or None)

    def on_set_parameters(self, client: Client, parameters: list[Parameter], request_id: str | None = None):
        self.bridge.refuse_unchecked_set(client)
        return self.bridge.parameter_list([p.name for p in parameters])


class FoxgloveBridge:
    def __init__(self, station) -> None:
        self.station = station
        self.context = foxglove.Context()
        self.server: foxglove.WebSocketServer | None = None
        self.geometry = ViewGeometry.from_vehicle(station.vehicle)
        self._json: dict[str, foxglove.Channel] = {
            topic: foxglove.Channel(topic, schema=foxglove.Schema(
                name=schema["title"], encoding="jsonschema", data=json.dumps(schema).encode()),
                message_encoding="json", context=self.context)
            for topic, schema in schemas.SCHEMAS.items()}
        self._tf = FrameTransformsChannel(scene.TRANSFORMS_TOPIC, context=self.context)
        self._scene = SceneUpdateChannel(scene.SCENE_TOPIC, context=self.context)
        self._log = LogChannel(scene.LOG_TOPIC, context=self.context)
        self._scene_at = float("-inf")
        self._pool_at = float("-inf")
        self._polled_at = float("-inf")
        #: the parameters as last published (read by the SDK's threads: replaced, never mutated)
        self._values: dict[str, Any] = {}
        self.messages = 0  # messages handed to the SDK (the benchmark's count)

    # --- life cycle ----------------------------------------------------------------------------
    def start(self) -> int:
        """Start the SDK's server on a free loopback port; returns the port."""
        self.refresh_parameters(publish=False)
        self.server = foxglove.start_server(
            name=f"gcs {self.station.vehicle.name}", host="127.0.0.1", port=0,
            capabilities=[Capability.Parameters], server_listener=_Listener(self),
            supported_encodings=["json"], context=self.context, message_backlog_size=BACKLOG)
        b = self.station.bus
        b.subscribe(bus.SHOWN, self._on_shown)
        b.subscribe(bus.EVENT, self._on_event)
        b.subscribe(bus.COMMAND, lambda c: self.refresh_parameters())
        subscribe_channels(b, self._note, self.station.vehicle_time)
        return self.server.port

    @property
    def port(self) -> int | None:
        return None if self.server is None else self.server.port

    def stop(self) -> None:
        if self.server is not None:
            self.server.stop()
            self.server = None

    # --- what the bus brings -------------------------------------------------------------------
    def _note(self, topic: str, message: dict) -> None:
        ch = self._json.get(topic)
        if ch is not None and ch.has_sinks():
            ch.log(schemas.encode(message))
            self.messages += 1

    def _on_shown(self, shown: bus.Shown) -> None:
        data = shown.data
        stamp = data.get("wall_time") or time.time()
        tel = self._json[schemas.TELEMETRY]
        if tel.has_sinks():
            tel.log(schemas.encode(data))
            self.messages += 1
        if self._tf.has_sinks():
            self._tf.log(scene.transforms(data, stamp))
            self.messages += 1
        now = time.monotonic()
        if self._scene.has_sinks() and now - self._scene_at >= 1.0 / SCENE_RATE_HZ:
            self._scene_at = now
            pool = now - self._pool_at >= scene.POOL_PERIOD_S
            if pool:
                self._pool_at = now
            self._scene.log(scene.scene(data, self.geometry, stamp, pool))
            self.messages += 1
        if now - self._polled_at >= PARAMETER_POLL_S:
            self._polled_at = now
            self.refresh_parameters()

    def _on_event(self, e: bus.Event) -> None:
        if self._log.has_sinks():
            self._log.log(scene.log_entry(e.code, e.severity, e.message, e.wall_time or time.time()))
            self.messages += 1

    # --- parameters ----------------------------------------------------------------------------
    def current_values(self) -> dict[str, Any]:
        st = self.station.state()
        return parameters.values(st, st["setpoint"])

    def refresh_parameters(self, publish: bool = True) -> None:
        """Take the parameters from the station's state; publish those that changed."""
        try:
            new = self.current_values()
        except (KeyError, TypeError):  # no state yet (the control process not answered)
            return
        changed = [k for k, v in new.items() if self._values.get(k, object()) != v]
        self._values = new
        if publish and changed and self.server is not None:
            self.server.publish_parameter_values(self.parameter_list(changed))

    def parameter_list(self, names: list[str] | None = None) -> list[Parameter]:
        values = self._values
        return [Parameter(n, value=values[n]) for n in (names if names is not None else list(values))
                if n in values and values[n] is not None]

    def parameter_json(self, names: list[str]) -> list[dict]:
        """The protocol's parameter objects of ``names`` (those with a value), for the front's answer."""
        values = self._values
        return [{"name": n, "value": values[n]} for n in names if values.get(n) is not None]

    def refuse_unchecked_set(self, client: Client) -> None:
        if self.server is not None:
            self.server.publish_status("parameters are set through the station's Foxglove port, which checks "
                                       "the token", StatusLevel.Error)
