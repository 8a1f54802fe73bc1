# Parameters of the foxglove_server node (ros__parameters layout): the live view in the
# Foxglove app, read-only. Open the address it logs (ws://127.0.0.1:8765) in the app with
# config/foxglove_layout.json.
# ros2 run lwa4_posture_control foxglove_server --ros-args --params-file config/foxglove_server.yaml
foxglove_server:
  ros__parameters:
    address: 127.0.0.1        # this machine only; 0.0.0.0 opens it to the network (warned)
    port: 8765                # 0 = any free port (logged)
    # topics: [...]           # default: every topic of the system but /rosout (layout.SYSTEM_TOPICS)
    max_rate: 60.0            # Hz per topic: the 1 kHz streams are thinned for the viewer
    link_frames: true         # the arm's link frames from /joint_states as FrameTransforms on /tf
    robot: lwa4d              # the arm (config/robots/<name>.yaml or a file): its link frames until /robot_description arrives
    robot_description_file: ""   # a URDF replacing the robot's model ("" = its own)
