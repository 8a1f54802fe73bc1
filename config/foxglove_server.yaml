# Parameters of the foxglove_server node at their defaults (ros__parameters layout).
# GENERATED from config/foxglove_server.parameters.yaml by tools/parameter_docs.py: edit the schema,
# not this file. Copy it to override values (--ros-args --params-file FILE), or
# pass -p name:=value; types are fixed (a double is written 1.0, not 1).
# Reference: docs/parameters.md. ros2 run lwa4_posture_control foxglove_server --ros-args --params-file config/foxglove_server.yaml
foxglove_server:
  ros__parameters:
    # IP address to serve on; 127.0.0.1 = local connections only, 0.0.0.0 opens it to the network
    # (warned; no authentication). (string)
    address: 127.0.0.1
    # TCP port; 0 = any free port (logged). (integer)
    port: 8765
    # Absolute names of the topics to serve (default: every topic of the system but /rosout); others
    # are served once a publisher appears. (string_array)
    topics: [/joint_states, /effort_controller/commands, /clock, /robot_description, /human/position, /posture_controller/tip_position, /posture_controller/tip_position_desired, /posture_controller/force_direction, /posture_controller/diagnostics, /posture_controller/markers, /human/body_points, /posture_controller/contact, /posture_controller/speed_scaling]
    # At most this many messages per second per channel for every client [Hz], decided before
    # anything is copied (a display's rate); 0 = every message. The recorder is not affected.
    # (double)
    max_rate: 30.0
    # Publish the arm's link frames from /joint_states as Foxglove FrameTransforms on /tf. (bool)
    link_frames: true
    # The arm: a packaged robot (config/robots/<name>.yaml: lwa4d, panda, ur5) or a robot
    # description file (docs/robots.md); its model, frames, locked joints and collision geometry.
    # Its joints, rest posture, scene and gains are parameters of their own (lwa4 demo --robot and
    # the launch file's robot:= pass them). (string)
    robot: lwa4d
    # A URDF replacing the robot's model for the link frames until /robot_description arrives; empty
    # = the robot's own. (string)
    robot_description_file: ''
