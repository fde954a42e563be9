"""The 3D view of the vehicle, served by viser from inside the station's process.

The station's control loop hands the view one telemetry-like sample per tick through
:meth:`VehicleView.update`. That call only swaps a reference, so the loop never waits on a
browser, on viser's message buffers or on numpy work for the scene. A daemon thread wakes at
most ``rate_hz`` times a second, takes the newest sample (older ones are simply dropped, as a
display only needs the present) and writes it into viser's scene handles.

The package is split by job:

* :mod:`gcs.server.view3d.frames`: pure frame maths, NED/FRD into viser's z-up world, quaternions;
* :mod:`gcs.scene.geometry`: :class:`ViewGeometry`, the vehicle and pool as drawn (shared with Foxglove);
* :mod:`gcs.server.view3d.scene`: building the viser scene once and writing a sample into it, and
  the thruster effort colours;
* :mod:`gcs.server.view3d.thread`: the drawing thread and its one-reference hand-over;
* :mod:`gcs.server.view3d.view`: :class:`VehicleView`, which owns server, scene and thread.
"""

from __future__ import annotations

from gcs.scene.geometry import ViewGeometry
from gcs.scene.style import EFFORT_NEGATIVE_RGB, EFFORT_POSITIVE_RGB, EFFORT_ZERO_RGB, effort_color
from gcs.server.view3d.frames import ned_to_viser_pose
from gcs.server.view3d.view import VehicleView

__all__ = [
    "EFFORT_NEGATIVE_RGB",
    "EFFORT_POSITIVE_RGB",
    "EFFORT_ZERO_RGB",
    "VehicleView",
    "ViewGeometry",
    "effort_color",
    "ned_to_viser_pose",
]
