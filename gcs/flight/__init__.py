"""The control process: everything that flies the vehicle, and only that.

- :mod:`.process`: the process itself (``python -m gcs.flight.process``), real-time scheduling,
  the channel to the server, what it keeps while no server is attached;
- :mod:`.flight`: :class:`~gcs.flight.flight.Flight`, the core, loop, link and failsafes
  together, and how commands are applied;
- :mod:`.loop`: the timed tick; :mod:`.core`: one tick's mathematics (estimate, reference,
  the laws of :mod:`gcs.control`, allocation);
- :mod:`.commands`: every action as a command (built anywhere, applied here);
- :mod:`.failsafe`: link, pilot, depth and saturation failsafes, the watchdog.

It never imports the server (an import contract, pyproject.toml); the server reaches it only
through :mod:`gcs.server.control_port`.
"""
