# Parameters of the posture_controller node at their defaults (ros__parameters layout).
# GENERATED from config/posture_controller.parameters.yaml by tools/parameter_docs.py: edit the schema,
# not this file. Copy it to override values (--ros-args --params-file FILE), or
# pass -p name:=value; types are fixed (a double is written 1.0, not 1).
# Reference: docs/parameters.md. ros2 run lwa4_posture_control posture_controller --ros-args --params-file config/posture_controller.yaml
posture_controller:
  ros__parameters:
    # Order of the joints in the commands; each of the URDF's joints once (joint states are matched
    # by name). (string_array)
    joints: [arm_1_joint, arm_2_joint, arm_3_joint, arm_4_joint, arm_5_joint, arm_6_joint, arm_7_joint]
    # The arm: a packaged robot (config/robots/<name>.yaml: lwa4d, panda, ur5) or a robot
    # description file (docs/robots.md); its model, frames, locked joints and collision geometry.
    # Its joints, rest posture, scene and gains are parameters of their own (lwa4 demo --robot and
    # the launch file's robot:= pass them). (string)
    robot: lwa4d
    # A URDF replacing the robot's model; empty = the robot's own (for lwa4d the package's
    # urdf/lwa4d.urdf). (string)
    robot_description_file: ''
    # The objective f of the self-motion, eq. (4) (core/control/objectives.py); maximize_pfl_speed
    # raises the path speed the ISO/TS 15066 limit permits (core/control/pfl_speed.py, needs a
    # person). (string, runtime)
    objective: minimize_force
    # Dynamics compensation: full (N_c = C q̇ + g) or paper (N_c = g). (string, runtime)
    compensation: full
    # Task-space stiffness K_p [1/s²], eq. (2). (double, runtime)
    kp: 400.0
    # Task-space damping K_v [1/s], eq. (2). (double, runtime)
    kv: 40.0
    # Null-space gain K_N [1/s], eq. (4). (double, runtime)
    kn: 50.0
    # Objective gain k, g = ±k∇f. (double, runtime)
    k: 2.0
    # Smallest singular value of J [m] below which J⁺ is damped. (double)
    damping_sigma_threshold: 0.04
    # Damping λ of J⁺ at σ_min = 0 [m]. (double)
    damping_lambda_max: 0.04
    # Self-motion avoids the URDF position limits inside this margin [rad]; 0 = off. (double,
    # runtime)
    joint_limit_margin: 0.2
    # Joint-limit avoidance speed target at a limit [rad/s]. (double, runtime)
    joint_limit_gain: 0.3
    # Null-space motion is scaled so that |q̇| ≤ fraction × URDF speed limit; 0 = off. (double,
    # runtime)
    speed_limit_fraction: 0.9
    # Force direction u while no person is known (arm_base_link; normalized, not all 0).
    # (double_array, runtime)
    default_direction: [1.0, 0.0, 0.0]
    # Time without a valid person input [s] (simulated) after which u falls back to
    # default_direction and no contact is evaluated. (double)
    human_timeout: 0.5
    # Person positions closer to the tip than this are ignored [m] (u undefined). (double)
    min_human_distance: 0.05
    # Low-pass time constant of u [s], so that u̇ and ġ stay bounded; 0 = no filter. (double)
    direction_time_constant: 0.1
    # Start gate: /joint_states is subscribed only once /effort_controller/commands has this many
    # readers (sim_arm, a recorder). (integer)
    wait_for_command_subscribers: 0
    # ... and each diagnostics topic (tip, desired tip, direction, diagnostics, contact, speed
    # scaling) this many (a recorder). (integer)
    wait_for_diagnostics_subscribers: 0
    # CPU wake-up latency held while the node runs [µs] (Linux PM QoS, /dev/cpu_dma_latency; needs
    # root or a udev rule, else one info line and nothing changes); -1 = leave the system setting.
    # (integer)
    cpu_dma_latency: 0
    # Rate of the auxiliary topics (tip_position, tip_position_desired, force_direction,
    # speed_scaling) in state-stamp time [Hz]; every cycle's values are in the diagnostics; 0 =
    # every cycle. (double)
    auxiliary_rate: 100.0
    # 1-99: SCHED_FIFO at this priority for every thread of the process, by default 50 as
    # ros2_control's controller manager gives its update thread; needs root, CAP_SYS_NICE or an
    # rtprio limit, else ONE warning saying how to grant it (docs/realtime.md) and normal
    # scheduling; 0 = normal (the explicit opt-out). (integer)
    realtime_priority: 50
    # CPU ids for every thread of the process, e.g. [1] (as ros2_control's cpu_affinity); CPUs this
    # process may not use are left out with a warning, and with none left it runs unpinned; [] =
    # every CPU. (integer_array)
    cpu_affinity: []
    # > 0: the trajectory's time waits while the tip error exceeds this [m] (a bounded catch-up
    # after the brakes); 0 = off. (double)
    trajectory_hold_error: 0.0
    # Where the objective acts: tip (the paper's: u from the tip toward the person) or contact (the
    # arm's closest point to the person, along u_c). (string)
    objective_point: tip
    # Body region of a /human/position point (a region of the body model); chest: a tracked person's
    # single point is the torso. (string)
    human_body_region: chest
    # Sphere radius of a /human/position point [m]. (double)
    human_radius: 0.15
    # One body region per /human/body_points pose (default: human_publisher's head, chest, left
    # hand, right hand). (string_array)
    body_point_regions: [skull_forehead, chest, hands_fingers, hands_fingers]
    # One sphere radius per /human/body_points pose [m]. (double_array)
    body_point_radii: [0.1, 0.15, 0.05, 0.05]
    # ISO/TS 15066 body regions (config/body_model.yaml's format); empty = the package's
    # config/body_model.yaml. (string)
    body_model_file: ''
    # Time over which the contact objective's gradient is blended when the closest pair switches
    # [s]; 0 = off. (double)
    contact_blend_time: 0.1
    # off, or iso_ts_15066: the path slows so that the predicted approach speed at the contact point
    # stays ≤ safety_factor × v_max (core/safety/governor.py). Quote off in YAML and on a command
    # line (-p speed_governor:="'off'"): a bare off reads as false. (string, runtime)
    speed_governor: 'off'
    # Fraction of the ISO/TS 15066 permissible speed v_max the governor allows. (double, runtime)
    safety_factor: 0.8
    # Zone around the person [m] within which v_c <= v_max holds; the governor acts from a stopping
    # margin (0.073 s of each pair's approach speed) before it. (double, runtime)
    pfl_distance: 0.3
    # Speed scaling σ (at most) while the person input is stale after one was seen. (double,
    # runtime)
    stale_scaling: 0.25
    trajectory:
      # The tip's path: closed_curve (amplitudes, duration), setpoint (setpoint) or waypoints
      # (waypoints, waypoint_times). (string)
      type: closed_curve
      # Closed curve amplitudes a_x, a_y, a_z [m]. (double_array)
      amplitudes: [0.08, 0.08, -0.04]
      # Closed curve period [s]. (double)
      duration: 20.0
      # Type setpoint: the point [m]; not set = the start position. (double_array)
      # setpoint: ...   (optional: not set by default)
      # Type waypoints: x1, y1, z1, x2, ... [m]. (double_array)
      # waypoints: ...   (optional: not set by default)
      # Type waypoints: one time per waypoint [s]; the start is prepended at t = 0. (double_array)
      # waypoint_times: ...   (optional: not set by default)
