# Universal Robots UR5 (CB series, 6 joints) from example-robot-data (pip install .[robots]):
# ur5_robot.urdf, collision geometry as meshes (package:// paths resolved against the package's
# share directory), taken as their convex hulls. The 3-D tip task leaves 3 redundant joints. Limits are the URDF's (±2π,
# elbow ±π; 3.15/3.2 rad/s; 150/28 N·m).
name: ur5
description: Universal Robots UR5 (CB series), 6 revolute joints (example-robot-data)
model: {package: example-robot-data, path: robots/ur_description/urdf/ur5_robot.urdf}
base_frame: base_link
tip_frame: tool0                 # the tool flange
joints: [shoulder_pan_joint, shoulder_lift_joint, elbow_joint, wrist_1_joint, wrist_2_joint, wrist_3_joint]
locked_joints: {}
q0_deg: [0.0, -70.0, 85.0, -105.0, -90.0, 0.0]   # elbow up, the tool pointing down
limit_overrides: {}
collision_links: all             # every moving link's mesh (the base is fixed)
collision_meshes: convex_hull    # each mesh's convex hull: its distance is at most the mesh's
                                 # (conservative), and one evaluation costs ~100x less
scene:
  default_direction: [1.0, 0.0, 0.0]
  path_amplitudes: [0.08, 0.08, -0.04]
  approach_point: [0.619, 0.109, 0.305]       # m, the tip at q0
  person: {center: [0.0, 0.0], radii: [1.2, 1.0], height: 0.5, approach_phase: 0.0}
controller:
  k: 10.0                        # the UR5's uᵀJJᵀu varies little over its self-motion: a larger gain
