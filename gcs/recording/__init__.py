"""Dive recording, recovery, replay and export.

* :mod:`~gcs.recording.schemas`: the channels of a dive file and their JSON schemas.
* :mod:`~gcs.recording.writer`: the recorder (armed period -> MCAP file, on its own thread).
* :mod:`~gcs.recording.recovery`: rebuilding a file cut short by a crash.
* :mod:`~gcs.recording.reader`: metadata and telemetry-by-time from a dive file.
* :mod:`~gcs.recording.summary`: a dive's summary (depth, RMSE, INT, alarms, depth profile).
* :mod:`~gcs.recording.library`: the recordings folder as a list of dives.
* :mod:`~gcs.recording.csv_export`: telemetry as CSV.
* :mod:`~gcs.recording.replay`: a recorded dive shown in place of live telemetry.
* :mod:`~gcs.recording.attach`: the recorder on the station's bus.
"""
