# Franka Emika Panda (7 joints) from example-robot-data (pip install .[robots]): the URDF whose
# collision geometry is cylinders and spheres (panda_collision.urdf; franka_ros, Apache-2.0),
# the gripper's fingers locked closed. Limits are the URDF's (franka_ros: speed 2.175/2.61 rad/s,
# effort 87/12 N·m).
name: panda
description: Franka Emika Panda with its hand, fingers locked (example-robot-data)
model: {package: example-robot-data, path: robots/panda_description/urdf/panda_collision.urdf}
base_frame: panda_link0
tip_frame: panda_hand_tcp        # between the fingertips
joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7]
locked_joints: {panda_finger_joint1: 0.0, panda_finger_joint2: 0.0}   # m, closed
q0_deg: [0.0, -45.0, 0.0, -135.0, 0.0, 90.0, 45.0]   # franka's "ready" posture
limit_overrides: {}
collision_links: all             # links 1-7, the hand and the fingers (link 0 is fixed)
scene:
  default_direction: [1.0, 0.0, 0.0]
  path_amplitudes: [0.08, 0.08, -0.04]        # m; the fast joints allow more, kept as the LWA4D's
  approach_point: [0.307, 0.0, 0.487]         # m, the tip at q0
  person: {center: [0.0, 0.0], radii: [1.1, 0.9], height: 0.6, approach_phase: 0.0}
controller: {}
