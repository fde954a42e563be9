"""The paper's experiments re-run in simulation (`gcs reproduce`) and their figures.

None of this runs in the station: it checks the control laws against the published results.
It is kept out of the runtime package so that the station never depends on what only the
reproduction needs, matplotlib above all, which is the optional ``paper`` extra
(:data:`PLOTS_EXTRA`). :mod:`gcs.offline.paper.reproduce` imports no plotting library; only
:mod:`gcs.offline.paper.plots` does, and only when figures are asked for.
"""

#: How to install what ``gcs reproduce --plots`` needs.
PLOTS_EXTRA = "pip install 'l2rov-gcs[paper]'"
