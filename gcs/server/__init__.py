"""The server process (``gcs run``): the web server, the dashboards' websockets, the 3D view,
the recorder and replay, missions and tuning jobs, and the control lease.

- :mod:`.run`: ``gcs run`` and ``gcs replay`` on uvicorn;
- :mod:`.station`: :class:`~gcs.server.station.Station`, the server's side of one flight, and
  the bus wired in one place;
- :mod:`.control_port`: the control process started, watched, restarted and talked to;
- :mod:`.api`: REST and websocket; :mod:`.view3d`: the viser scene;
- :mod:`.auth`, :mod:`.hub`, :mod:`.alarm_log`: tokens and the lease, telemetry fan-out, the
  alarm panel.
"""
