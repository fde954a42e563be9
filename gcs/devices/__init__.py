"""Virtual vehicles for ``gcs device``, to fly the station's real links without hardware:
:mod:`.board` (the serial vehicle board's protocol over a pseudo-terminal or TCP) and
:mod:`.ardusub` (an ArduSub autopilot over MAVLink, following ArduPilot's source)."""
