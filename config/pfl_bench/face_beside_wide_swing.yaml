# A wide swing between two stations, a coworker's face beside each end (the face is the
# region where the LWA4D's speed binds: F_s 65 N, c_T 1, k 75 N/mm). Format:
# lwa4_posture_control/pfl_bench/scenario.py; run by `lwa4 pfl-bench` (docs/posture-suite.md).
description: a coworker's face beside each end of a wide swing
duration: 8.0              # s simulated per run (the governed lap is longer than 5.2 s)
params:
  trajectory:
    type: waypoints
    # rest tip of q0 -> one end -> the other end -> back to the rest tip (rest to rest,
    # minimum-jerk segments); the swing is mostly joint 1, within 0.9 of the speed limits
    waypoints: [-0.5, -0.15, 0.73,  -0.5, 0.15, 0.73,  -0.4958, 0.0, 0.7270]  # m
    waypoint_times: [1.4, 3.8, 5.2]                                        # s
person:
  points:
    - {name: left_face, region: face, radius: 0.08, position: [-0.50, -0.30, 0.73]}
    - {name: right_face, region: face, radius: 0.08, position: [-0.50, 0.30, 0.73]}
