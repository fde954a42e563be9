"""The vehicle as the station draws it, whatever draws it: the viser 3D view
(:mod:`gcs.server.view3d`) and Foxglove, live (:mod:`gcs.server.foxglove`) and in recorded dives.

* :mod:`gcs.scene.geometry`: :class:`~gcs.scene.geometry.ViewGeometry`, the hull, thrusters and pool;
* :mod:`gcs.scene.attitude`: the NED attitude quaternion and the rotation between two directions;
* :mod:`gcs.scene.foxglove`: one sample as Foxglove's well-known messages (frames, scene, log).

No viser here: a station started with ``--no-view`` still draws for Foxglove without loading it.
"""
