# A handover: the swing brings a part to a receiver's hand with their face close above it,
# and fetches the next one from a giver on the other side, whose face is beside the pick
# point. Format: lwa4_posture_control/pfl_bench/scenario.py (docs/posture-suite.md).
description: handover toward a hand with the head nearby, a giver on the other side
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
    - {name: receiver_hand, region: hands_fingers, radius: 0.05, position: [-0.50, -0.25, 0.73]}
    - {name: receiver_face, region: face, radius: 0.08, position: [-0.52, -0.30, 0.78]}
    - {name: giver_face, region: face, radius: 0.08, position: [-0.50, 0.30, 0.76]}
    - {name: giver_hand, region: hands_fingers, radius: 0.05, position: [-0.55, 0.26, 0.55]}
