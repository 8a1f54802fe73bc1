# The UR5's version of config/pfl_bench/person_walking_through.yaml: positions in its base frame,
# placed around its rest tip. Format: lwa4_posture_control/pfl_bench/scenario.py
# (docs/posture-suite.md); run by `lwa4 pfl-bench --robot ur5`.
robot: ur5
description: a person (skeleton) walking across behind the swing and back
duration: 10.0            # s simulated per run (longer than the governed lap of every objective that completes one)
params:
  trajectory:
    type: waypoints
    # rest tip of q0 -> the ends of a ±0.25 m swing in y, twice, 0.55 s per stroke -> back to the
    # rest tip (minimum-jerk segments; the joints stay within 0.9 of their speed limits, 3.15-3.2 rad/s):
    # fast enough that the tip's approach exceeds the hands' and forearms' budget (~1.2 m/s)
    waypoints: [0.6, -0.141, 0.3,  0.6, 0.359, 0.3,  0.6, -0.141, 0.3,  0.6, 0.359, 0.3,  0.6189, 0.1091, 0.3047]  # m
    waypoint_times: [0.6, 1.15, 1.7, 2.25, 2.85]                           # s
person:
  points:
    - {name: face, region: face, radius: 0.08, position: [0.85, 0.109, 0.35]}
    - {name: skull, region: skull_forehead, radius: 0.1, position: [0.93, 0.109, 0.4]}
    - {name: neck, region: neck, radius: 0.06, position: [0.91, 0.109, 0.15]}
    - {name: chest, region: chest, radius: 0.15, position: [1.0, 0.109, -0.05]}
    - {name: left_hand, region: hands_fingers, radius: 0.05, position: [0.7, 0.309, 0.0]}
    - {name: right_hand, region: hands_fingers, radius: 0.05, position: [0.7, -0.091, 0.0]}
  motion:                  # o(tau) = -A cos(2 pi clip((tau - start)/duration, 0, 1)) direction
    direction: [0, 1, 0]
    amplitude: 0.3         # m: from -0.3 across to +0.3 and back
    start: 0.3             # s of path time
    duration: 2.2          # s of path time
