# Parameters of the human_publisher node at their defaults (ros__parameters layout).
# GENERATED from config/human_publisher.parameters.yaml by tools/parameter_docs.py: edit the schema,
# not this file. Copy it to override values (--ros-args --params-file FILE), or
# pass -p name:=value; types are fixed (a double is written 1.0, not 1).
# Reference: docs/parameters.md. ros2 run lwa4_posture_control human_publisher --ros-args --params-file config/human_publisher.yaml
human_publisher:
  ros__parameters:
    # Publish rate [Hz]. (double)
    rate: 30.0
    # fixed: the person stands at position; walk: an ellipse around the arm
    # (core/safety/person_path.py). (string)
    mode: walk
    # header.frame_id of the messages (posture_controller accepts only its robot's base frame; lwa4d
    # arm_base_link). (string)
    frame_id: arm_base_link
    # Mode fixed: the person's position [m]. (double_array)
    position: [0.0, 1.0, 0.9]
    # Mode walk: the ellipse's centre (x, y) [m]. (double_array)
    center: [0.0, 0.0]
    # Mode walk: the ellipse's semi-axes (r_x, r_y) [m], each > 0. (double_array)
    radii: [1.2, 1.0]
    # Mode walk: z of the person's position [m]. (double)
    height: 0.9
    # Mode walk: one lap [s] (60 s: a slow stroll the posture can keep up with). (double)
    period: 60.0
    # Mode walk: start point on the lap (fraction of a lap; 0 = the +x side). (double)
    phase: 0.0
    # Mode walk: once per lap, step toward approach_point. (bool)
    approach: true
    # The point approached [m]; default the tip at the rest posture q0. (double_array)
    approach_point: [-0.496, 0.0, 0.727]
    # Closest distance of the person's position to approach_point [m]. (double)
    approach_distance: 0.25
    # Where on the lap the approach happens (fraction of a lap; 0.5 = the -x side). (double)
    approach_phase: 0.5
    # Also publish /human/body_points (geometry_msgs/PoseArray, positions only, in the layout
    # above). (bool)
    body_points: true
    # The reaching hand's centre stops this far short of approach_point [m]. (double)
    reach_distance: 0.15
    # On use_sim_time: hold the path's t = 0 sample (stamp 0) until each topic has this many matched
    # subscribers, then publish it, repeated at rate until /clock arrives (lwa4 demo: 2); 0 =
    # nothing before /clock. (integer)
    wait_for_subscribers: 0
