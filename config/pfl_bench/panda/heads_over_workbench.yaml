# The Franka Emika Panda's version of config/pfl_bench/heads_over_workbench.yaml: positions in its base frame,
# placed around its rest tip. Format: lwa4_posture_control/pfl_bench/scenario.py
# (docs/posture-suite.md); run by `lwa4 pfl-bench --robot panda`.
robot: panda
description: two faces leaning over the bench the swing crosses, a hand and a forearm at its ends
duration: 10.0            # s simulated per run (longer than the governed lap of every objective that completes one)
params:
  trajectory:
    type: waypoints
    # rest tip of q0 -> the ends of a ±0.25 m swing in y, twice, 0.55 s per stroke -> back to the
    # rest tip (minimum-jerk segments; the joints stay within 0.9 of their speed limits, 2.175-2.61 rad/s):
    # fast enough that the tip's approach exceeds the hands' and forearms' budget (~1.2 m/s)
    waypoints: [0.45, -0.25, 0.45,  0.45, 0.25, 0.45,  0.45, -0.25, 0.45,  0.45, 0.25, 0.45,  0.3069, 0.0, 0.4869]  # m
    waypoint_times: [0.6, 1.15, 1.7, 2.25, 2.85]                           # s
person:
  points:
    - {name: left_face, region: face, radius: 0.08, position: [0.6, -0.5, 0.65]}
    - {name: right_face, region: face, radius: 0.08, position: [0.6, 0.5, 0.65]}
    - {name: left_hand, region: hands_fingers, radius: 0.05, position: [0.45, -0.38, 0.45]}
    - {name: right_forearm, region: lower_arms_wrists, radius: 0.04, position: [0.45, 0.38, 0.45]}
    - {name: elbow, region: upper_arms_elbows, radius: 0.05, position: [0.45, 0.0, 0.25]}
