"""What both processes of the station share: the telemetry sample, the bus's topics and
events, alarms, units, clocks, the refusals (errors), the channel between the processes and
the configuration whose flight part crosses it.

Nothing here imports either side: the control process (:mod:`gcs.flight`) and the server
(:mod:`gcs.server`) both build on it.
"""
