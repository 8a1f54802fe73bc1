# A small safety map of the Panda (docs/robots.md): config/pfl_scenario.yaml's wide 10 s lap
# of the closed curve (the ISO/TS 15066 speed governor, the objectives at the arm's closest
# point to the person) around the Panda's rest tip (0.31, 0, 0.49) m, a face at 8 positions
# beside the path, two objectives: 16 scenarios.
#   lwa4 sweep --out out/sweep_panda --scenarios config/sweep_panda.yaml
robot: panda
params: pfl_scenario.yaml   # posture_controller parameters, relative to this file
duration: 14.0              # simulated seconds per scenario (longer than one lap)
path_duration: 10.0         # one lap of the closed curve [s]
governor: iso_ts_15066
objective_point: contact
objectives: [none, minimize_force]
human:
  body_region: face
  x: [0.35, 0.5]            # m, panda_link0
  y: [-0.45, -0.35]
  z: [0.45, 0.6]
