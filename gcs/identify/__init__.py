"""System identification of the vehicle from its own dives (``gcs identify``).

``manoeuvre`` plans the closed-loop excitation the pilot flies; ``data`` reads a dive's signals;
``estimate`` fits inertia, damping, buoyancy and thruster lag per axis with intervals;
``report`` words the result and writes the vehicle overlay (the plots are
:mod:`gcs.offline.paper.identify_plots`, with the other figures); ``command`` is what the
station's identification commands do on the control loop. Nothing here runs on the loop except
``command`` and ``manoeuvre`` (which only plan a reference).
"""
