# Parameters of the sim_arm node at their defaults (ros__parameters layout).
# GENERATED from config/sim_arm.parameters.yaml by tools/parameter_docs.py: edit the schema,
# not this file. Copy it to override values (--ros-args --params-file FILE), or
# pass -p name:=value; types are fixed (a double is written 1.0, not 1).
# Reference: docs/parameters.md. ros2 run lwa4_posture_control sim_arm --ros-args --params-file config/sim_arm.yaml
sim_arm:
  ros__parameters:
    # realtime: a wall-clock loop with a zero-order hold of the latest command (a deadline missed by
    # more than half a period re-bases the schedule, counted as an overrun, as ros2_control's
    # controller manager does); lockstep: one period per answered state (reproducible, as fast as
    # the loop allows). (string)
    mode: realtime
    # Control and state rate [Hz]. (double)
    rate: 1000.0
    # RK4 physics step [s]; must divide 1/rate. (double)
    physics_dt: 0.001
    # The arm: a packaged robot (config/robots/<name>.yaml: lwa4d, panda, ur5) or a robot
    # description file (docs/robots.md); its model, frames, locked joints and collision geometry.
    # Its joints, rest posture, scene and gains are parameters of their own (lwa4 demo --robot and
    # the launch file's robot:= pass them). (string)
    robot: lwa4d
    # A URDF replacing the robot's model; empty = the robot's own (for lwa4d the package's
    # urdf/lwa4d.urdf). (string)
    robot_description_file: ''
    # Start posture [rad], in the joints order, one value per joint; default the paper's rest
    # posture q0 = [0, -25, 0, -35, 0, -10, 0] deg. (double_array)
    initial_positions: [0.0, -0.4363323129985824, 0.0, -0.6108652381980153, 0.0, -0.17453292519943295, 0.0]
    # Time without a valid command after which the brakes hold the arm [s] (simulated time in
    # realtime, wall time in lockstep). (double)
    command_timeout: 0.1
    # Order of the joints in commands and joint states; each of the URDF's joints once.
    # (string_array)
    joints: [arm_1_joint, arm_2_joint, arm_3_joint, arm_4_joint, arm_5_joint, arm_6_joint, arm_7_joint]
    # Viscous joint friction [N·m·s/rad]: one value for every joint, or one per joint in the joints
    # order (refused if the physics step cannot integrate it stably). (double_array)
    friction: [0.0]
    # Simulated time after which the node exits [s]; 0 = run until stopped. (double)
    duration: 0.0
    # .npz path written at exit with t, q, qd, tau per control step (the offline log layout); empty
    # = off. (string)
    state_log: ''
    # Hold state 0 until this many /joint_states subscribers matched. (integer)
    wait_for_subscribers: 0
    # ... and this many /clock subscribers (nodes on use_sim_time, a recorder). (integer)
    wait_for_clock_subscribers: 0
    # CPU wake-up latency held while the node runs [µs] (Linux PM QoS, /dev/cpu_dma_latency; needs
    # root or a udev rule, else one info line and nothing changes); -1 = leave the system setting.
    # (integer)
    cpu_dma_latency: 0
    # 1-99: SCHED_FIFO at this priority for every thread of the process, by default 50 as
    # ros2_control's controller manager gives its update thread; needs root, CAP_SYS_NICE or an
    # rtprio limit, else ONE warning saying how to grant it (docs/realtime.md) and normal
    # scheduling; 0 = normal (the explicit opt-out); lockstep asks for nothing. (integer)
    realtime_priority: 50
    # CPU ids for every thread of the process, e.g. [0] (as ros2_control's cpu_affinity); CPUs this
    # process may not use are left out with a warning, and with none left it runs unpinned; [] =
    # every CPU. (integer_array)
    cpu_affinity: []
    # Wall time between "progress: <simulated s>" lines on stdout [s] (not the ROS log, so not in a
    # bag; lwa4 demo reads them); 0 = none. (double)
    progress_period: 0.0
