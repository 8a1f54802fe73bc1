# SCHUNK LWA 4D (7 joints), the package's own URDF (urdf/lwa4d.urdf, written from
# lwa4d_model.yaml's public data). The default robot: these values are the package's
# defaults (test/core/robot/test_description.py checks that they equal the configs).
name: lwa4d
description: SCHUNK LWA 4D, 7 revolute joints (urdf/lwa4d.urdf)
model: {package: lwa4_posture_control, path: urdf/lwa4d.urdf}
base_frame: arm_base_link        # the top of the pedestal
tip_frame: arm_ee_link           # the tool flange
joints: [arm_1_joint, arm_2_joint, arm_3_joint, arm_4_joint, arm_5_joint, arm_6_joint, arm_7_joint]
locked_joints: {}
q0_deg: [0.0, -25.0, 0.0, -35.0, 0.0, -10.0, 0.0]   # the paper's rest posture
limit_overrides: {}              # the URDF's limits are finite (lwa4d_model.yaml, from the source)
collision_links: all
scene:
  default_direction: [1.0, 0.0, 0.0]          # u without a person (the paper's x axis)
  path_amplitudes: [0.08, 0.08, -0.04]        # m, the closed curve around the rest tip
  approach_point: [-0.496, 0.0, 0.727]        # m, the tip at q0: the simulated person steps toward it
  person: {center: [0.0, 0.0], radii: [1.2, 1.0], height: 0.9, approach_phase: 0.5}
controller: {}                   # the package's gains (config/posture_controller.yaml)
