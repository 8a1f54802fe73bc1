"""Safety maps at scale: grids of offline experiments run on Dask (``lwa4 sweep``).

ROS-free, like the core it calls. One concept a module:

- ``spec``: the scenario file (docs/sweep.md), validated on load, and the
  cartesian product it stands for; a scenario's id is a hash of its canonical settings.
- ``scenario``: settings → ``core.offline.experiment.ExperimentConfig`` (one function) and the task
  that runs one scenario and returns its result row.
- ``store``: the output directory (``spec.json``, one atomic JSON file per finished scenario,
  ``results.parquet``).
- ``engine``: the Dask cluster (local or remote), the worker warm-up plugin, the run loop.
- ``progress_bar``: the terminal progress line.
- ``figures``: heat maps over the person's position and the objective comparison.
- ``cli``: the ``lwa4 sweep`` subcommand.
"""
