# A small safety map for `lwa4 sweep --out out/sweep --scenarios config/sweep_example.yaml`
# (format: docs/sweep.md): the power-and-force-limiting
# scenario of config/pfl_scenario.yaml (a wide 10 s lap of the closed curve that swings the
# shoulder, the ISO/TS 15066 speed governor, the objectives at the arm's closest point to the
# person) with a face at 12 positions beside the path, three objectives: 36 scenarios.
#
# The face (F_s = 65 N, c_T = 1, k = 75 N/mm) is the region where the permissible speed binds
# at the LWA4D's joint speeds. The run lasts longer than one lap so that the lap time, which
# the governor stretches where it slows the path, is measured everywhere.
params: pfl_scenario.yaml   # posture_controller parameters, relative to this file
duration: 14.0              # simulated seconds per scenario
path_duration: 10.0         # one lap of the closed curve [s]
governor: iso_ts_15066      # off | iso_ts_15066
objective_point: contact    # tip | contact
objectives:                 # the first one is the reference of the difference map
  - none
  - minimize_force
  - minimize_effective_mass
human:
  body_region: face
  x: [-0.55, -0.45, -0.35]  # m, arm_base_link (the rest tip is at x = -0.50, y = 0, z = 0.73)
  y: [-0.5, -0.4]
  z: [0.65, 0.8]
