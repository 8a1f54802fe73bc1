# Parameters of the human_publisher node (ros__parameters layout): a simulated person whose
# position is published on /human/position (geometry_msgs/PointStamped) for posture_controller,
# and (body_points: true) the person's body points on /human/body_points (geometry_msgs/PoseArray,
# positions only, orientation identity). Body points, index -> point (region, radius): the layout
# that config/posture_controller.yaml's body_point_regions / body_point_radii describe:
#   0 head       (skull_forehead, 0.10 m)  0.40 m above the chest
#   1 chest      (chest, 0.15 m)           = /human/position
#   2 left hand  (hands_fingers, 0.05 m)   hanging 0.45 m below the chest, 0.22 m to the left
#   3 right hand (hands_fingers, 0.05 m)   hanging; reaches toward approach_point during the approach
human_publisher:
  ros__parameters:
    rate: 30.0                        # publish rate [Hz]
    mode: walk                        # fixed | walk
    frame_id: arm_base_link           # header.frame_id (posture_controller accepts only its robot's base frame)
    position: [0.0, 1.0, 0.9]         # mode fixed: the person's position [m]
    # mode walk: an ellipse around the arm at chest height (core/human_path.py)
    center: [0.0, 0.0]                # ellipse centre (x, y) [m]
    radii: [1.2, 1.0]                 # semi-axes (r_x, r_y) [m]
    height: 0.9                       # z of the person's position [m]
    period: 60.0                      # one lap [s] (a slow stroll, ~0.12 m/s: the posture can keep up)
    phase: 0.0                        # start point on the lap (fraction 0..1; 0 = +x side)
    approach: true                    # once per lap, step toward approach_point
    approach_point: [-0.496, 0.0, 0.727]  # the tip at the rest posture q0 [m]
    approach_distance: 0.25           # closest distance to approach_point [m]
    approach_phase: 0.5               # where on the lap the approach happens (0.5 = -x side)
    body_points: true                 # also publish /human/body_points (layout above)
    reach_distance: 0.15              # m; the reaching hand's centre stops this far short of approach_point
    wait_for_subscribers: 0           # use_sim_time: hold the t = 0 sample (stamp 0) until each topic has this
                                      # many subscribers, then publish it once before /clock (lwa4 demo: 2); 0 = none
