# Parameter schema of the foxglove_server node (generate_parameter_library format): every
# parameter's type, default, description, read_only and validation, in one place.
# docs/parameters.md, the README's node tables and config/foxglove_server.yaml are generated
# from it (python tools/parameter_docs.py).
foxglove_server:
  address:
    type: string
    default_value: 127.0.0.1
    read_only: true
    description: IP address to serve on; 127.0.0.1 = local connections only, 0.0.0.0 opens it to the network (warned; no authentication).
  port:
    type: int
    default_value: 8765
    read_only: true
    description: TCP port; 0 = any free port (logged).
    validation:
      bounds<>: [0, 65535]
  topics:
    type: string_array
    default_value:
      - /joint_states
      - /effort_controller/commands
      - /clock
      - /robot_description
      - /human/position
      - /posture_controller/tip_position
      - /posture_controller/tip_position_desired
      - /posture_controller/force_direction
      - /posture_controller/diagnostics
      - /posture_controller/markers
      - /human/body_points
      - /posture_controller/contact
      - /posture_controller/speed_scaling
    read_only: true
    description: >-
      Absolute names of the topics to serve (default: every topic of the system but /rosout);
      others are served once a publisher appears.
    validation:
      not_empty<>: []
      unique<>: []
  max_rate:
    type: double
    default_value: 30.0
    read_only: true
    description: At most this many messages per second per channel for every client [Hz], decided before anything is copied (a display's rate); 0 = every message. The recorder is not affected.
    validation:
      gt_eq<>: [0.0]
      lt_eq<>: [1000.0]
  link_frames:
    type: bool
    default_value: true
    read_only: true
    description: Publish the arm's link frames from /joint_states as Foxglove FrameTransforms on /tf.
  robot:
    type: string
    default_value: lwa4d
    read_only: true
    description: >-
      The arm: a packaged robot (config/robots/<name>.yaml: lwa4d, panda, ur5) or a robot
      description file (docs/robots.md); its model, frames, locked joints and collision
      geometry. Its joints, rest posture, scene and gains are parameters of their own
      (lwa4 demo --robot and the launch file's robot:= pass them).
  robot_description_file:
    type: string
    default_value: ""
    read_only: true
    description: A URDF replacing the robot's model for the link frames until /robot_description arrives; empty = the robot's own.
