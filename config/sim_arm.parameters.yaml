# Parameter schema of the sim_arm node (generate_parameter_library format): every parameter's
# type, default, description, read_only and validation, in one place. docs/parameters.md,
# the README's node tables and config/sim_arm.yaml are generated from it
# (python tools/parameter_docs.py); checks that need the robot model (joints, sizes) are in
# lwa4_posture_control/nodes/sim_arm.py.
sim_arm:
  mode:
    type: string
    default_value: realtime
    read_only: true
    description: >-
      realtime: a wall-clock loop with a zero-order hold of the latest command (a deadline
      missed by more than half a period re-bases the schedule, counted as an overrun, as
      ros2_control's controller manager does); lockstep: one period per answered state
      (reproducible, as fast as the loop allows).
    validation:
      one_of<>: [[realtime, lockstep]]
  rate:
    type: double
    default_value: 1000.0
    read_only: true
    description: Control and state rate [Hz].
    validation:
      gt<>: [0.0]
  physics_dt:
    type: double
    default_value: 0.001
    read_only: true
    description: RK4 physics step [s]; must divide 1/rate.
    validation:
      gt<>: [0.0]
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
    description: A URDF replacing the robot's model; empty = the robot's own (for lwa4d the package's urdf/lwa4d.urdf).
  initial_positions:
    type: double_array
    default_value: [0.0, -0.4363323129985824, 0.0, -0.6108652381980153, 0.0, -0.17453292519943295, 0.0]
    read_only: true
    description: >-
      Start posture [rad], in the joints order, one value per joint; default the paper's rest
      posture q0 = [0, -25, 0, -35, 0, -10, 0] deg.
  command_timeout:
    type: double
    default_value: 0.1
    read_only: true
    description: >-
      Time without a valid command after which the brakes hold the arm [s] (simulated time in
      realtime, wall time in lockstep).
    validation:
      gt<>: [0.0]
  joints:
    type: string_array
    default_value: [arm_1_joint, arm_2_joint, arm_3_joint, arm_4_joint, arm_5_joint, arm_6_joint, arm_7_joint]
    read_only: true
    description: Order of the joints in commands and joint states; each of the URDF's joints once.
    validation:
      not_empty<>: []
      unique<>: []
  friction:
    type: double_array
    default_value: [0.0]
    read_only: true
    description: >-
      Viscous joint friction [N·m·s/rad]: one value for every joint, or one per joint in the
      joints order (refused if the physics step cannot integrate it stably).
    validation:
      lower_element_bounds<>: [0.0]
  duration:
    type: double
    default_value: 0.0
    read_only: true
    description: Simulated time after which the node exits [s]; 0 = run until stopped.
    validation:
      gt_eq<>: [0.0]
  state_log:
    type: string
    default_value: ""
    read_only: true
    description: >-
      .npz path written at exit with t, q, qd, tau per control step (the offline log layout);
      empty = off.
  wait_for_subscribers:
    type: int
    default_value: 0
    read_only: true
    description: Hold state 0 until this many /joint_states subscribers matched.
    validation:
      gt_eq<>: [0]
  wait_for_clock_subscribers:
    type: int
    default_value: 0
    read_only: true
    description: >-
      ... and this many /clock subscribers (nodes on use_sim_time, a recorder).
    validation:
      gt_eq<>: [0]
  cpu_dma_latency:
    type: int
    default_value: 0
    read_only: true
    description: >-
      CPU wake-up latency held while the node runs [µs] (Linux PM QoS, /dev/cpu_dma_latency;
      needs root or a udev rule, else one info line and nothing changes); -1 = leave the
      system setting.
    validation:
      gt_eq<>: [-1]
  realtime_priority:
    type: int
    default_value: 50
    read_only: true
    description: >-
      1-99: SCHED_FIFO at this priority for every thread of the process, by default 50 as
      ros2_control's controller manager gives its update thread; needs root, CAP_SYS_NICE or
      an rtprio limit, else ONE warning saying how to grant it (docs/realtime.md) and normal
      scheduling; 0 = normal (the explicit opt-out); lockstep asks for nothing.
    validation:
      bounds<>: [0, 99]
  cpu_affinity:
    type: int_array
    default_value: []
    read_only: true
    description: >-
      CPU ids for every thread of the process, e.g. [0] (as ros2_control's cpu_affinity); CPUs
      this process may not use are left out with a warning, and with none left it runs
      unpinned; [] = every CPU.
    validation:
      lower_element_bounds<>: [0]
  progress_period:
    type: double
    default_value: 0.0
    read_only: true
    description: >-
      Wall time between "progress: <simulated s>" lines on stdout [s] (not the ROS log, so not
      in a bag; lwa4 demo reads them); 0 = none.
    validation:
      gt_eq<>: [0.0]
