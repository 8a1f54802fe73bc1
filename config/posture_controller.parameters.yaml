# Parameter schema of the posture_controller node (generate_parameter_library format): every
# parameter's type, default, description, read_only (false: `ros2 param set` changes it while
# the node runs) and validation, in one place. docs/parameters.md, the README's node tables and
# config/posture_controller.yaml are generated from it (python tools/parameter_docs.py). The
# offline runs (`lwa4 experiment --params`, `lwa4 sweep`, `lwa4 analyze --params`) validate
# their files against it too (core/control/config.py). Checks that need the robot or the body
# model (joint names, body regions, a non-zero direction) are in the code that uses them.
posture_controller:
  joints:
    type: string_array
    default_value: [arm_1_joint, arm_2_joint, arm_3_joint, arm_4_joint, arm_5_joint, arm_6_joint, arm_7_joint]
    read_only: true
    description: Order of the joints in the commands; each of the URDF's joints once (joint states are matched by name).
    validation:
      not_empty<>: []
      unique<>: []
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
  objective:
    type: string
    default_value: minimize_force
    read_only: false
    description: The objective f of the self-motion, eq. (4) (core/control/objectives.py); maximize_pfl_speed raises the path speed the ISO/TS 15066 limit permits (core/control/pfl_speed.py, needs a person).
    validation:
      one_of<>: [[minimize_force, maximize_force, minimize_effective_mass, none, maximize_pfl_speed]]
  compensation:
    type: string
    default_value: full
    read_only: false
    description: "Dynamics compensation: full (N_c = C q̇ + g) or paper (N_c = g)."
    validation:
      one_of<>: [[full, paper]]
  kp:
    type: double
    default_value: 400.0
    read_only: false
    description: Task-space stiffness K_p [1/s²], eq. (2).
    validation:
      gt<>: [0.0]
  kv:
    type: double
    default_value: 40.0
    read_only: false
    description: Task-space damping K_v [1/s], eq. (2).
    validation:
      gt<>: [0.0]
  kn:
    type: double
    default_value: 50.0
    read_only: false
    description: Null-space gain K_N [1/s], eq. (4).
    validation:
      gt_eq<>: [0.0]
  k:
    type: double
    default_value: 2.0
    read_only: false
    description: Objective gain k, g = ±k∇f.
    validation:
      gt_eq<>: [0.0]
  damping_sigma_threshold:
    type: double
    default_value: 0.04
    read_only: true
    description: Smallest singular value of J [m] below which J⁺ is damped.
    validation:
      gt_eq<>: [0.0]
  damping_lambda_max:
    type: double
    default_value: 0.04
    read_only: true
    description: Damping λ of J⁺ at σ_min = 0 [m].
    validation:
      gt_eq<>: [0.0]
  joint_limit_margin:
    type: double
    default_value: 0.2
    read_only: false
    description: Self-motion avoids the URDF position limits inside this margin [rad]; 0 = off.
    validation:
      gt_eq<>: [0.0]
  joint_limit_gain:
    type: double
    default_value: 0.3
    read_only: false
    description: Joint-limit avoidance speed target at a limit [rad/s].
    validation:
      gt_eq<>: [0.0]
  speed_limit_fraction:
    type: double
    default_value: 0.9
    read_only: false
    description: Null-space motion is scaled so that |q̇| ≤ fraction × URDF speed limit; 0 = off.
    validation:
      bounds<>: [0.0, 1.0]
  default_direction:
    type: double_array
    default_value: [1.0, 0.0, 0.0]
    read_only: false
    description: Force direction u while no person is known (arm_base_link; normalized, not all 0).
    validation:
      fixed_size<>: [3]
  human_timeout:
    type: double
    default_value: 0.5
    read_only: true
    description: >-
      Time without a valid person input [s] (simulated) after which u falls back to
      default_direction and no contact is evaluated.
    validation:
      gt<>: [0.0]
  min_human_distance:
    type: double
    default_value: 0.05
    read_only: true
    description: Person positions closer to the tip than this are ignored [m] (u undefined).
    validation:
      gt_eq<>: [0.0]
  direction_time_constant:
    type: double
    default_value: 0.1
    read_only: true
    description: Low-pass time constant of u [s], so that u̇ and ġ stay bounded; 0 = no filter.
    validation:
      gt_eq<>: [0.0]
  wait_for_command_subscribers:
    type: int
    default_value: 0
    read_only: true
    description: >-
      Start gate: /joint_states is subscribed only once /effort_controller/commands has this
      many readers (sim_arm, a recorder).
    validation:
      gt_eq<>: [0]
  wait_for_diagnostics_subscribers:
    type: int
    default_value: 0
    read_only: true
    description: >-
      ... and each diagnostics topic (tip, desired tip, direction, diagnostics, contact, speed
      scaling) this many (a recorder).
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
  auxiliary_rate:
    type: double
    default_value: 100.0
    read_only: true
    description: >-
      Rate of the auxiliary topics (tip_position, tip_position_desired, force_direction,
      speed_scaling) in state-stamp time [Hz]; every cycle's values are in the diagnostics;
      0 = every cycle.
    validation:
      gt_eq<>: [0.0]
  realtime_priority:
    type: int
    default_value: 50
    read_only: true
    description: >-
      1-99: SCHED_FIFO at this priority for every thread of the process, by default 50 as
      ros2_control's controller manager gives its update thread; needs root, CAP_SYS_NICE or
      an rtprio limit, else ONE warning saying how to grant it (docs/realtime.md) and normal
      scheduling; 0 = normal (the explicit opt-out).
    validation:
      bounds<>: [0, 99]
  cpu_affinity:
    type: int_array
    default_value: []
    read_only: true
    description: >-
      CPU ids for every thread of the process, e.g. [1] (as ros2_control's cpu_affinity); CPUs
      this process may not use are left out with a warning, and with none left it runs
      unpinned; [] = every CPU.
    validation:
      lower_element_bounds<>: [0]
  trajectory_hold_error:
    type: double
    default_value: 0.0
    read_only: true
    description: >-
      > 0: the trajectory's time waits while the tip error exceeds this [m] (a bounded catch-up
      after the brakes); 0 = off.
    validation:
      gt_eq<>: [0.0]
  objective_point:
    type: string
    default_value: tip
    read_only: true
    description: >-
      Where the objective acts: tip (the paper's: u from the tip toward the person) or contact
      (the arm's closest point to the person, along u_c).
    validation:
      one_of<>: [[tip, contact]]
  human_body_region:
    type: string
    default_value: chest
    read_only: true
    description: >-
      Body region of a /human/position point (a region of the body model); chest: a tracked
      person's single point is the torso.
  human_radius:
    type: double
    default_value: 0.15
    read_only: true
    description: Sphere radius of a /human/position point [m].
    validation:
      gt_eq<>: [0.0]
  body_point_regions:
    type: string_array
    default_value: [skull_forehead, chest, hands_fingers, hands_fingers]
    read_only: true
    description: >-
      One body region per /human/body_points pose (default: human_publisher's head, chest,
      left hand, right hand).
  body_point_radii:
    type: double_array
    default_value: [0.10, 0.15, 0.05, 0.05]
    read_only: true
    description: One sphere radius per /human/body_points pose [m].
    validation:
      lower_element_bounds<>: [0.0]
  body_model_file:
    type: string
    default_value: ""
    read_only: true
    description: >-
      ISO/TS 15066 body regions (config/body_model.yaml's format); empty = the package's
      config/body_model.yaml.
  contact_blend_time:
    type: double
    default_value: 0.1
    read_only: true
    description: >-
      Time over which the contact objective's gradient is blended when the closest pair
      switches [s]; 0 = off.
    validation:
      gt_eq<>: [0.0]
  speed_governor:
    type: string
    default_value: "off"
    read_only: false
    description: >-
      off, or iso_ts_15066: the path slows so that the predicted approach speed at the contact
      point stays ≤ safety_factor × v_max (core/safety/governor.py). Quote off in YAML and on a
      command line (-p speed_governor:="'off'"): a bare off reads as false.
    validation:
      one_of<>: [["off", iso_ts_15066]]
  safety_factor:
    type: double
    default_value: 0.8
    read_only: false
    description: Fraction of the ISO/TS 15066 permissible speed v_max the governor allows.
    validation:
      gt<>: [0.0]
      lt_eq<>: [1.0]
  pfl_distance:
    type: double
    default_value: 0.3
    read_only: false
    description: >-
      Zone around the person [m] within which v_c <= v_max holds; the governor acts from a
      stopping margin (0.073 s of each pair's approach speed) before it.
    validation:
      gt_eq<>: [0.0]
  stale_scaling:
    type: double
    default_value: 0.25
    read_only: false
    description: Speed scaling σ (at most) while the person input is stale after one was seen.
    validation:
      bounds<>: [0.0, 1.0]
  trajectory:
    type:
      type: string
      default_value: closed_curve
      read_only: true
      description: "The tip's path: closed_curve (amplitudes, duration), setpoint (setpoint) or waypoints (waypoints, waypoint_times)."
      validation:
        one_of<>: [[closed_curve, setpoint, waypoints]]
    amplitudes:
      type: double_array
      default_value: [0.08, 0.08, -0.04]
      read_only: true
      description: Closed curve amplitudes a_x, a_y, a_z [m].
      validation:
        fixed_size<>: [3]
    duration:
      type: double
      default_value: 20.0
      read_only: true
      description: Closed curve period [s].
      validation:
        gt<>: [0.0]
    setpoint:
      type: double_array
      read_only: true
      description: "Type setpoint: the point [m]; not set = the start position."
      validation:
        fixed_size<>: [3]
    waypoints:
      type: double_array
      read_only: true
      description: "Type waypoints: x1, y1, z1, x2, ... [m]."
    waypoint_times:
      type: double_array
      read_only: true
      description: "Type waypoints: one time per waypoint [s]; the start is prepended at t = 0."
