# Parameters of the posture_controller node (ros__parameters layout). The offline
# experiment (`lwa4 experiment`) reads the same file, so both use the same gains.
posture_controller:
  ros__parameters:
    joints: [arm_1_joint, arm_2_joint, arm_3_joint, arm_4_joint, arm_5_joint, arm_6_joint, arm_7_joint]
    robot: lwa4d                      # the arm: config/robots/<name>.yaml or a robot description file (docs/robots.md); joints and gains for it: RobotDescription.node_parameters
    robot_description_file: ""        # empty: the robot's own model (lwa4d: the package's urdf/lwa4d.urdf)
    objective: minimize_force         # minimize_force | maximize_force | minimize_effective_mass | none
    compensation: full                # full (N_c = C q̇ + g) | paper (N_c = g)
    kp: 400.0                         # task-space stiffness K_p [1/s²]
    kv: 40.0                          # task-space damping K_v [1/s]
    kn: 50.0                          # null-space gain K_N [1/s], eq. (4)
    k: 2.0                            # objective gain k, g = ±k∇f
    damping_sigma_threshold: 0.04     # σ_min of J [m] below which J⁺ is damped
    damping_lambda_max: 0.04          # damping λ [m] at σ_min = 0
    joint_limit_margin: 0.2           # rad; self-motion avoids URDF position limits inside this margin (0: off)
    joint_limit_gain: 0.3             # rad/s; avoidance speed target at a limit
    speed_limit_fraction: 0.9         # null-space motion scaled so |q̇| <= fraction x URDF speed limit (0: off)
    default_direction: [1.0, 0.0, 0.0]  # force direction u when no human is known (base frame)
    human_timeout: 0.5                # s without a valid human position -> default_direction
    min_human_distance: 0.05          # m; closer human positions are ignored (u undefined)
    direction_time_constant: 0.1      # s; low-pass of u so that ġ stays bounded
    wait_for_command_subscribers: 0   # subscribe /joint_states only once /effort_controller/commands has this many readers (sim_arm, a recorder)
    wait_for_diagnostics_subscribers: 0  # ... and each diagnostics topic this many (a recorder)
    cpu_dma_latency: 0                # µs of CPU wake-up latency held while running (/dev/cpu_dma_latency, needs root); -1: system setting
    auxiliary_rate: 100.0             # Hz of state stamps; tip_position, tip_position_desired, force_direction, speed_scaling thinned to it (their values are in the diagnostics every cycle); 0: every cycle
    realtime_priority: 0              # SCHED_FIFO priority 1..99 for the process (ros2_control's RT thread: 50; needs root/CAP_SYS_NICE); 0 = normal
    cpu_affinity: []                  # CPU ids for every thread of the process, e.g. [1] (ros2_control's cpu_affinity); [] = every CPU
    trajectory_hold_error: 0.0        # m; > 0: trajectory time waits while the tip error exceeds this (e.g. 0.005)
    objective_point: tip              # tip (the paper's: u from the tip toward the person) | contact (closest arm point, along u_c)
    human_body_region: chest          # body region of a /human/position point (config/body_model.yaml); chest: a tracked person's point is the torso
    human_radius: 0.15                # m; sphere radius of a /human/position point
    body_point_regions: [skull_forehead, chest, hands_fingers, hands_fingers]  # one region per /human/body_points pose (human_publisher: head, chest, hands)
    body_point_radii: [0.10, 0.15, 0.05, 0.05]  # m; one sphere radius per /human/body_points pose
    body_model_file: ""               # ISO/TS 15066 body regions; empty: the package's config/body_model.yaml
    contact_blend_time: 0.1           # s; the contact objective's gradient is blended over this when the closest pair switches (0: off)
    speed_governor: "off"             # "off" | iso_ts_15066: the path slows so the predicted approach speed at the contact point stays <= safety_factor x v_max (quote off: YAML reads a bare off as false)
    safety_factor: 0.8                # (0, 1]; fraction of the ISO/TS 15066 permissible speed v_max the governor allows
    pfl_distance: 0.3                 # m; the governor acts while the nearest person point is this close to the arm (>= the stopping distance, README)
    stale_scaling: 0.25               # [0, 1]; speed scaling (at most) while the person input is stale after one was seen
    trajectory:
      type: closed_curve              # closed_curve | setpoint | waypoints
      amplitudes: [0.08, 0.08, -0.04] # closed curve a_x, a_y, a_z [m]
      duration: 20.0                  # closed curve period [s]
      # setpoint: [-0.45, 0.0, 0.70]          # type setpoint: the point [m]; omitted = start position
      # waypoints: [-0.45, 0.05, 0.70, -0.40, 0.0, 0.65]  # type waypoints: x1, y1, z1, x2, ... [m]
      # waypoint_times: [3.0, 6.0]             # one time per waypoint [s]; start is prepended at t=0
