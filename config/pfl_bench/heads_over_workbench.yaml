# Two people leaning over a shared workbench from both sides, their faces above the bench a
# little beyond the ends of the swing that crosses it, their hands resting on the bench.
# Format: lwa4_posture_control/pfl_bench/scenario.py (docs/posture-suite.md).
description: two faces leaning over the bench the swing crosses, hands on the bench
duration: 8.0
params:
  trajectory:
    type: waypoints
    # rest tip of q0 -> one end -> the other end -> back to the rest tip (rest to rest,
    # minimum-jerk segments); the swing is mostly joint 1, within 0.9 of the speed limits
    waypoints: [-0.5, -0.15, 0.73,  -0.5, 0.15, 0.73,  -0.4958, 0.0, 0.7270]  # m
    waypoint_times: [1.4, 3.8, 5.2]                                        # s
person:
  points:
    - {name: left_face, region: face, radius: 0.08, position: [-0.55, -0.30, 0.78]}
    - {name: right_face, region: face, radius: 0.08, position: [-0.55, 0.30, 0.78]}
    - {name: left_hand, region: hands_fingers, radius: 0.05, position: [-0.60, -0.30, 0.50]}
    - {name: right_hand, region: hands_fingers, radius: 0.05, position: [-0.60, 0.30, 0.50]}
