# Parameter schema of the human_publisher node (generate_parameter_library format): every
# parameter's type, default, description, read_only and validation, in one place.
# docs/parameters.md, the README's node tables and config/human_publisher.yaml are generated
# from it (python tools/parameter_docs.py). The body points, index -> point (region, radius in
# posture_controller's body_point_regions / body_point_radii): 0 head (skull_forehead, 0.10 m),
# 1 chest (chest, 0.15 m; = /human/position), 2 left hand, 3 right hand (hands_fingers, 0.05 m;
# the right hand reaches toward approach_point during the approach).
human_publisher:
  rate:
    type: double
    default_value: 30.0
    read_only: true
    description: Publish rate [Hz].
    validation:
      gt<>: [0.0]
      lt_eq<>: [1000.0]
  mode:
    type: string
    default_value: walk
    read_only: true
    description: "fixed: the person stands at position; walk: an ellipse around the arm (core/safety/person_path.py)."
    validation:
      one_of<>: [[fixed, walk]]
  frame_id:
    type: string
    default_value: arm_base_link
    read_only: true
    description: header.frame_id of the messages (posture_controller accepts only its robot's base frame; lwa4d arm_base_link).
  position:
    type: double_array
    default_value: [0.0, 1.0, 0.9]
    read_only: true
    description: "Mode fixed: the person's position [m]."
    validation:
      fixed_size<>: [3]
  center:
    type: double_array
    default_value: [0.0, 0.0]
    read_only: true
    description: "Mode walk: the ellipse's centre (x, y) [m]."
    validation:
      fixed_size<>: [2]
  radii:
    type: double_array
    default_value: [1.2, 1.0]
    read_only: true
    description: "Mode walk: the ellipse's semi-axes (r_x, r_y) [m], each > 0."
    validation:
      fixed_size<>: [2]
  height:
    type: double
    default_value: 0.9
    read_only: true
    description: "Mode walk: z of the person's position [m]."
  period:
    type: double
    default_value: 60.0
    read_only: true
    description: "Mode walk: one lap [s] (60 s: a slow stroll the posture can keep up with)."
    validation:
      gt<>: [0.0]
  phase:
    type: double
    default_value: 0.0
    read_only: true
    description: "Mode walk: start point on the lap (fraction of a lap; 0 = the +x side)."
  approach:
    type: bool
    default_value: true
    read_only: true
    description: "Mode walk: once per lap, step toward approach_point."
  approach_point:
    type: double_array
    default_value: [-0.496, 0.0, 0.727]
    read_only: true
    description: The point approached [m]; default the tip at the rest posture q0.
    validation:
      fixed_size<>: [3]
  approach_distance:
    type: double
    default_value: 0.25
    read_only: true
    description: Closest distance of the person's position to approach_point [m].
    validation:
      gt<>: [0.0]
  approach_phase:
    type: double
    default_value: 0.5
    read_only: true
    description: Where on the lap the approach happens (fraction of a lap; 0.5 = the -x side).
  body_points:
    type: bool
    default_value: true
    read_only: true
    description: Also publish /human/body_points (geometry_msgs/PoseArray, positions only, in the layout above).
  reach_distance:
    type: double
    default_value: 0.15
    read_only: true
    description: The reaching hand's centre stops this far short of approach_point [m].
    validation:
      gt_eq<>: [0.0]
  wait_for_subscribers:
    type: int
    default_value: 0
    read_only: true
    description: >-
      On use_sim_time: hold the path's t = 0 sample (stamp 0) until each topic has this many
      matched subscribers, then publish it, repeated at rate until /clock arrives (lwa4 demo:
      2); 0 = nothing before /clock.
    validation:
      gt_eq<>: [0]
