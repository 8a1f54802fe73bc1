# Parameters of the recorder node at their defaults (ros__parameters layout).
# GENERATED from config/recorder.parameters.yaml by tools/parameter_docs.py: edit the schema,
# not this file. Copy it to override values (--ros-args --params-file FILE), or
# pass -p name:=value; types are fixed (a double is written 1.0, not 1).
# Reference: docs/parameters.md. ros2 run lwa4_posture_control recorder --ros-args --params-file config/recorder.yaml
recorder:
  ros__parameters:
    # Bag directory to create; empty = lwa4_<YYYYmmdd_HHMMSS> in the working directory. An existing
    # path is refused: bags are never overwritten. (string)
    output: ''
    # Absolute names of the topics to record (default: every topic of the system). The system's
    # topics are subscribed at start-up with the contract's QoS (adapted to an incompatible
    # publisher), others once a publisher appears. (string_array)
    topics: [/joint_states, /effort_controller/commands, /clock, /robot_description, /human/position, /posture_controller/tip_position, /posture_controller/tip_position_desired, /posture_controller/force_direction, /posture_controller/diagnostics, /posture_controller/markers, /rosout, /human/body_points, /posture_controller/contact, /posture_controller/speed_scaling]
    # Time between polls of the ROS graph for topics of unknown type [s]. (double)
    poll_period: 0.5
    # Time between MCAP chunk flushes [s]; a SIGKILL loses at most about this much. (double)
    flush_period: 0.5
    # 1-99: SCHED_FIFO for every thread, by default 20, below the loops' 50: it then waits only for
    # the loops, not for other processes, and may lag but not lose; refused by the OS, one warning
    # and normal scheduling; 0 = normal. (integer)
    realtime_priority: 20
    # Keep-last history depth of each subscription (5000: 5 s at 1 kHz, as the recorder may lag
    # behind real-time loops). (integer)
    depth: 5000
