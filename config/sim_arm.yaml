# Parameters of the sim_arm node (ros__parameters layout): the simulated LWA4D.
sim_arm:
  ros__parameters:
    mode: realtime                    # realtime (wall clock, zero-order hold) | lockstep (one step per answered state)
    rate: 1000.0                      # control/state rate [Hz]
    physics_dt: 0.001                 # RK4 physics step [s]; must divide 1/rate
    robot: lwa4d                      # the arm: config/robots/<name>.yaml or a robot description file (docs/robots.md)
    robot_description_file: ""        # empty: the robot's own model (lwa4d: the package's urdf/lwa4d.urdf)
    # rest posture q0 = [0, -25, 0, -35, 0, -10, 0] deg, in the `joints` order [rad]
    initial_positions: [0.0, -0.4363323129985824, 0.0, -0.6108652381980153, 0.0, -0.17453292519943295, 0.0]
    command_timeout: 0.1              # s without a valid command -> brakes (simulated time in realtime, wall time in lockstep)
    joints: [arm_1_joint, arm_2_joint, arm_3_joint, arm_4_joint, arm_5_joint, arm_6_joint, arm_7_joint]
    friction: 0.0                     # viscous joint friction [N·m·s/rad], one value or one per joint
    duration: 0.0                     # s of simulated time after which the node exits (0 = run forever)
    state_log: ""                     # .npz path: t, q, qd, tau per control step written at exit ("" = off)
    wait_for_subscribers: 0           # hold state 0 until this many /joint_states subscribers matched
    wait_for_clock_subscribers: 0     # ... and this many /clock subscribers (nodes on use_sim_time, a recorder)
    cpu_dma_latency: 0                # µs of CPU wake-up latency held while running (/dev/cpu_dma_latency, needs root); -1: system setting
    realtime_priority: 0              # SCHED_FIFO priority 1..99 for the process (ros2_control's RT thread: 50; needs root/CAP_SYS_NICE); 0 = normal
    cpu_affinity: []                  # CPU ids for every thread of the process, e.g. [0] (ros2_control's cpu_affinity); [] = every CPU
    progress_period: 0.0              # s of wall time between "progress: <simulated s>" lines on stdout (0 = none; lwa4 demo reads them)
