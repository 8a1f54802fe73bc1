# The UR5's version of config/pfl_bench/handover_head_nearby.yaml: positions in its base frame,
# placed around its rest tip. Format: lwa4_posture_control/pfl_bench/scenario.py
# (docs/posture-suite.md); run by `lwa4 pfl-bench --robot ur5`.
robot: ur5
description: handover toward a hand with the head nearby, a giver on the other side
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
    - {name: receiver_hand, region: hands_fingers, radius: 0.05, position: [0.6, -0.271, 0.3]}
    - {name: receiver_forearm, region: lower_arms_wrists, radius: 0.04, position: [0.62, -0.291, 0.2]}
    - {name: receiver_face, region: face, radius: 0.08, position: [0.75, -0.391, 0.55]}
    - {name: giver_face, region: face, radius: 0.08, position: [0.7, 0.629, 0.4]}
    - {name: giver_hand, region: hands_fingers, radius: 0.05, position: [0.65, 0.489, 0.18]}
