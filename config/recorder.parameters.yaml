# Parameter schema of the recorder node (generate_parameter_library format): every parameter's
# type, default, description, read_only and validation, in one place. docs/parameters.md, the
# README's node tables and config/recorder.yaml are generated from it
# (python tools/parameter_docs.py).
recorder:
  output:
    type: string
    default_value: ""
    read_only: true
    description: >-
      Bag directory to create; empty = lwa4_<YYYYmmdd_HHMMSS> in the working directory. An
      existing path is refused: bags are never overwritten.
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
      - /rosout
      - /human/body_points
      - /posture_controller/contact
      - /posture_controller/speed_scaling
    read_only: true
    description: >-
      Absolute names of the topics to record (default: every topic of the system). The
      system's topics are subscribed at start-up with the contract's QoS (adapted to an
      incompatible publisher), others once a publisher appears.
    validation:
      not_empty<>: []
      unique<>: []
  poll_period:
    type: double
    default_value: 0.5
    read_only: true
    description: Time between polls of the ROS graph for topics of unknown type [s].
    validation:
      gt<>: [0.0]
  flush_period:
    type: double
    default_value: 0.5
    read_only: true
    description: Time between MCAP chunk flushes [s]; a SIGKILL loses at most about this much.
    validation:
      gt<>: [0.0]
  realtime_priority:
    type: int
    default_value: 20
    read_only: true
    description: >-
      1-99: SCHED_FIFO for every thread, by default 20, below the loops' 50: it then waits
      only for the loops, not for other processes, and may lag but not lose; refused by the
      OS, one warning and normal scheduling; 0 = normal.
    validation:
      bounds<>: [0, 99]
  depth:
    type: int
    default_value: 5000
    read_only: true
    description: >-
      Keep-last history depth of each subscription (5000: 5 s at 1 kHz, as the recorder may lag
      behind real-time loops).
    validation:
      gt_eq<>: [1]
