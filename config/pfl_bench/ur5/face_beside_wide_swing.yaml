# The UR5's version of config/pfl_bench/face_beside_wide_swing.yaml: positions in its base frame,
# placed around its rest tip. Format: lwa4_posture_control/pfl_bench/scenario.py
# (docs/posture-suite.md); run by `lwa4 pfl-bench --robot ur5`.
robot: ur5
description: a coworker's face beside each end of a wide swing
duration: 10.0            # s simulated per run (longer than the governed lap of every objective that completes one)
params:
  trajectory:
    type: waypoints
    # rest tip of q0 -> one end -> the other end -> back to the rest tip (rest to rest,
    # minimum-jerk segments), in front of the arm (+x), the tool pointing down as in its rest posture
    waypoints: [0.6, -0.141, 0.3,  0.6, 0.359, 0.3,  0.6189, 0.1091, 0.3047]  # m
    waypoint_times: [0.8, 1.8, 2.6]                                        # s
person:
  points:
    - {name: left_face, region: face, radius: 0.08, position: [0.6, -0.341, 0.3]}
    - {name: right_face, region: face, radius: 0.08, position: [0.6, 0.559, 0.3]}
