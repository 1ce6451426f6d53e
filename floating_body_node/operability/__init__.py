"""
Operability over a scatter diagram: the case grid, its statistics, on Dask.

The layer above the simulator: a case (sea state, heading, crane) is run
through the package's own frequency-domain RAOs (:mod:`..core.frequency_domain`)
and the node's own pipeline (:mod:`..node.pipeline`); the cases are tasks of a
Dask cluster (:mod:`.engine`), and the results one CSV row each (:mod:`.table`).

- :mod:`.cases`: the grid of cases, the scatter diagram, per-case seeds.
- :mod:`.frequency`: standard deviations and 3-hour most probable maxima.
- :mod:`.time_domain`: lift windows predicted by the node against the exact response.
- :mod:`.table`: the CSV, ``--resume``, error rows.
- :mod:`.engine`: LocalCluster or an existing scheduler, progress bar.
- :mod:`.study`: one case's task and the whole run (``floating-body operability``).
- :mod:`.figures`: Hs x Tp heat maps per heading, polar operability.
- :mod:`.command`: the options and the run of ``floating-body operability``.
"""
