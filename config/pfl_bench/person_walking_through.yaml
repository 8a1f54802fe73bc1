# A person walks through the workspace behind the swing's line and back, once per lap, in step
# with the task (the motion follows the path time; scenario.py): a skeleton of face, skull,
# neck, chest and hands. Format: lwa4_posture_control/pfl_bench/scenario.py.
description: a person (skeleton) walking across behind the swing and back
duration: 8.0
params:
  trajectory:
    type: waypoints
    # rest tip of q0 -> one end -> the other end -> back to the rest tip (rest to rest,
    # minimum-jerk segments); the swing is mostly joint 1, within 0.9 of the speed limits
    waypoints: [-0.5, -0.15, 0.73,  -0.5, 0.15, 0.73,  -0.4958, 0.0, 0.7270]  # m
    waypoint_times: [1.4, 3.8, 5.2]                                        # s
person:
  points:                  # at the middle of the walk (offset 0); the walk adds o(tau)
    - {name: face, region: face, radius: 0.08, position: [-0.60, 0.0, 0.73]}
    - {name: skull, region: skull_forehead, radius: 0.10, position: [-0.68, 0.0, 0.78]}
    - {name: neck, region: neck, radius: 0.06, position: [-0.66, 0.0, 0.53]}
    - {name: chest, region: chest, radius: 0.15, position: [-0.66, 0.0, 0.33]}
    - {name: left_hand, region: hands_fingers, radius: 0.05, position: [-0.56, 0.20, 0.23]}
    - {name: right_hand, region: hands_fingers, radius: 0.05, position: [-0.56, -0.20, 0.23]}
  motion:                  # o(tau) = -A cos(2 pi clip((tau - start)/duration, 0, 1)) direction
    direction: [0, 1, 0]
    amplitude: 0.28        # m: from y = -0.28 across to +0.28 and back
    start: 0.6             # s of path time
    duration: 4.0          # s of path time
