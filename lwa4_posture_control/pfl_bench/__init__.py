"""The power-and-force-limiting benchmark suite (``lwa4 pfl-bench``; docs/posture-suite.md):
collaborative-cell scenarios where the ISO/TS 15066 limit binds, the closed-loop lap time of
each objective with the speed governor on, and the oracle's bound on what any posture could
buy. ROS-free. Not a certified safety function: estimates in simulation.

Modules: ``scenario`` (the files in config/pfl_bench/, validated), ``run`` (one closed-loop
run of a scenario), ``oracle`` (T_best from sampled IK over the self-motion manifold),
``suite`` (the runs on Dask and the table), ``cli`` (the command).
"""

from .scenario import BenchScenario, load_scenario, load_suite

__all__ = ["BenchScenario", "load_scenario", "load_suite"]
