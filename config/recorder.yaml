# Parameters of the recorder node (ros__parameters layout).
# ros2 run lwa4_posture_control recorder --ros-args --params-file config/recorder.yaml -p output:=my_bag
recorder:
  ros__parameters:
    output: ""            # bag directory to create; "" = lwa4_<YYYYmmdd_HHMMSS>; never overwritten
    topics:               # system topics subscribed at start-up (contract QoS, adapted to an
                          # incompatible publisher); other topics once a publisher appears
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
      - /rosout
      - /human/body_points
      - /posture_controller/contact
      - /posture_controller/speed_scaling
    poll_period: 0.5      # s between polls of the ROS graph for topics of unknown type
    flush_period: 0.5     # s between MCAP chunk flushes (a SIGKILL loses at most about this)
    realtime_priority: 20  # 1..99: SCHED_FIFO below the loops' 50 (it may lag, never lose); refused: one warning, normal priority (docs/realtime.md); 0 = normal (lockstep runs)
    depth: 5000           # keep-last history depth of each subscription (5 s at 1 kHz: the recorder may lag behind real-time loops)
