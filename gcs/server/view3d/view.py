"""The 3D view as the station uses it: one object that owns the viser server, the scene and
the thread that draws, and that starts and stops them in the right order.

viser behaviours this module relies on (viser 1.1.1):

* ``ViserServer(host, port)`` binds in its constructor. If ``port`` is taken it silently tries
  ``port + 1``, ``port + 2`` ... (up to 1000 attempts), and ``server.get_port()`` returns the
  port actually bound (``port=0`` lets the OS choose). The environment variable
  ``_VISER_PORT_OVERRIDE`` replaces the requested port.
* The constructor waits without a timeout for the server thread to bind. If no bind ever
  succeeds (for instance an unresolvable host name) it never returns, so the host is resolved
  here first to turn that hang into an immediate error.
* The web client is served over plain HTTP on the same port as the websocket: ``GET /`` is
  viser's single-file ``index.html``.
* Messages queued after ``server.stop()`` trigger a warning, so :meth:`VehicleView.close`
  stops the pusher thread before it stops the server.
* That page is one self-contained file, ``viser/client/build/index.html`` in viser's package
  (the directory viser serves from); it connects its websocket to the URL in its ``websocket``
  query parameter, else to its own address with the query dropped. The station serves that
  file itself and relays the websocket behind its tokens (:mod:`gcs.server.api.view3d_proxy`), so viser
  binds the loopback address only and no browser talks to it directly.
* Each websocket is its own client (``server.on_client_connect`` hands out a
  :class:`viser.ClientHandle`, listed by ``get_clients()`` once its camera has reported): its
  ``camera`` is that browser's alone, and GUI added through ``client.gui`` shows in that browser
  only. "Follow vehicle" is such a per-client checkbox, so one viewer following never moves
  another viewer's camera.
"""

from __future__ import annotations

import atexit
import socket
import threading
from pathlib import Path

import viser

from gcs.scene.geometry import ViewGeometry
from gcs.server.view3d.scene import Scene, follow_camera
from gcs.server.view3d.thread import Pusher

#: The scene is written at most this often: a browser draws at 30-60 Hz, and every write is a
#: websocket message to every viewer.
MAX_RATE_HZ = 30.0
#: viser's web client, the one file its own HTTP server answers ``GET /`` with.
CLIENT_PAGE = Path(viser.__file__).resolve().parent / "client" / "build" / "index.html"
#: What each viewer's "Follow vehicle" starts as: off, so a camera only moves for the viewer who
#: asked for it.
FOLLOW_BY_DEFAULT = False


class VehicleView:
    """A viser server showing the vehicle, its reference pose, its thrusters and its trail.

    ``update`` is safe to call from the control loop at any rate; the scene follows at up to
    ``rate_hz``. Scene handles are exposed (``vehicle``, ``hull``, ``ghost``, ``thrusters``,
    ``thrust_vectors``, ``trail``, ``server``; all of them on :attr:`scene`) so the station can
    add GUI or overlays, and so tests can read back what was pushed. :attr:`pusher` is the
    thread that draws. Each viewer has its own "Follow vehicle" (:meth:`follow_box`).

    Args:
        geometry: vehicle and pool geometry.
        host: address to bind. The station keeps the loopback default and serves the view
            through its own port, behind its tokens (:mod:`gcs.server.api.view3d_proxy`): viser has
            no access control of its own.
        port: requested port. viser moves to the next free port if it is taken; read
            :attr:`port` for the one actually used.
        rate_hz: maximum scene update rate.
        trail_length, trail_min_step_m: the trail's size and spacing, as
            :class:`~gcs.server.view3d.scene.Scene` takes them.
    """

    def __init__(
        self,
        geometry: ViewGeometry,
        host: str = "127.0.0.1",
        port: int = 8080,
        rate_hz: float = 20.0,
        *,
        trail_length: int = 2000,
        trail_min_step_m: float = 0.005,
    ) -> None:
        if not 0 < rate_hz <= MAX_RATE_HZ:
            raise ValueError(f"rate_hz must be in (0, {MAX_RATE_HZ:g}], got {rate_hz}")
        if trail_length < 2:
            raise ValueError(f"trail_length must be at least 2, got {trail_length}")
        if not 0 <= port <= 65535:
            raise ValueError(f"port must be in 0..65535, got {port}")
        # viser's constructor blocks forever if it can never bind; an unresolvable host is the
        # likely cause, so fail fast here instead.
        try:
            socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
        except socket.gaierror as e:
            raise ValueError(f"cannot resolve host {host!r} for the 3D view: {e}") from e

        self.geometry = geometry
        self.rate_hz = float(rate_hz)

        self.server = viser.ViserServer(host=host, port=port, label="Vehicle 3D", verbose=False)
        #: The port viser actually bound; may differ from the one requested.
        self.port: int = self.server.get_port()
        self.host = host
        try:
            # The view sits in a small frame of a dark dashboard: dark, with its (empty)
            # control panel collapsed out of the way.
            self.server.gui.configure_theme(dark_mode=True, show_share_button=False)
            self.server.gui.main_panel.minimize()
            self.scene = Scene(self.server, geometry, trail_length=trail_length,
                               trail_min_step_m=trail_min_step_m)
        except BaseException:
            self.server.stop()
            raise
        s = self.scene
        self.water, self.floor, self.vehicle, self.hull = s.water, s.floor, s.vehicle, s.hull
        self.thrusters, self.thrust_vectors = s.thrusters, s.thrust_vectors
        self.ghost, self.ghost_hull, self.trail = s.ghost, s.ghost_hull, s.trail
        self.buoyancy, self.depth_scale = s.buoyancy, s.depth_scale

        # One "Follow vehicle" per viewer: client id -> (client, its checkbox). Filled from
        # viser's thread pool, read by the drawing thread, hence the lock.
        self._follow_lock = threading.Lock()
        self._follow: dict[int, tuple[viser.ClientHandle, viser.GuiCheckboxHandle]] = {}
        # Camera writes come from the drawing thread and from a viewer's checkbox callback;
        # one at a time, so a camera is never half moved by one and half by the other.
        self._camera_lock = threading.Lock()
        self.server.on_client_connect(self._viewer_joined)
        self.server.on_client_disconnect(self._viewer_left)
        s.followers = self.followers
        s.camera_lock = self._camera_lock

        self._closed = False
        self.pusher = Pusher(self.scene.render, self.rate_hz)
        # viser registers its own stop() with atexit; registering after it means this runs
        # first (LIFO), so at interpreter exit the pusher is stopped before the server and
        # never writes into a stopped server.
        atexit.register(self.close)

    def _viewer_joined(self, client: viser.ClientHandle) -> None:
        """Give a new viewer its own "Follow vehicle" (off until that viewer turns it on)."""
        box = client.gui.add_checkbox(
            "Follow vehicle", initial_value=FOLLOW_BY_DEFAULT,
            hint="your camera moves with the vehicle, keeping its angle and distance "
                 "(other viewers' cameras are theirs)")

        @box.on_update
        def _(_event) -> None:
            # Turned on between two samples (a paused replay sends none): look at the vehicle
            # now rather than at the next sample.
            pos = self.scene.last_position
            if box.value and pos is not None:
                with self._camera_lock:
                    follow_camera(client, pos)

        with self._follow_lock:
            self._follow[client.client_id] = (client, box)

    def _viewer_left(self, client: viser.ClientHandle) -> None:
        with self._follow_lock:
            self._follow.pop(client.client_id, None)

    def follow_box(self, client_id: int) -> viser.GuiCheckboxHandle | None:
        """The "Follow vehicle" checkbox of one viewer (None: no such viewer, or not yet set up)."""
        with self._follow_lock:
            entry = self._follow.get(client_id)
        return None if entry is None else entry[1]

    def followers(self) -> list[viser.ClientHandle]:
        """The viewers who asked their camera to follow the vehicle, still connected.

        viser runs connect and disconnect callbacks in its thread pool, so a disconnect can be
        handled before the connect that it undoes: entries of clients viser no longer lists are
        dropped here too, and a departed viewer is never written to.
        """
        live = self.server.get_clients()
        with self._follow_lock:
            for cid in [cid for cid in self._follow if cid not in live]:
                del self._follow[cid]
            return [client for client, box in self._follow.values() if box.value]

    def update(self, sample: dict) -> None:
        """Remember ``sample`` as the newest state; returns immediately, never waiting for a
        draw in progress (see :meth:`Pusher.offer <gcs.server.view3d.thread.Pusher.offer>`)."""
        self.pusher.offer(sample)

    def close(self) -> None:
        """Stop the pusher thread, then the viser server (which frees the port). Idempotent."""
        if self._closed:
            return
        self._closed = True
        atexit.unregister(self.close)
        self.pusher.close()
        self.server.stop()

    def __enter__(self) -> VehicleView:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
