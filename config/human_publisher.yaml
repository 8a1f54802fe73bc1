# Parameters of the human_publisher node (ros__parameters layout): a simulated person whose
# position is published on /human/position (geometry_msgs/PointStamped) for posture_controller.
human_publisher:
  ros__parameters:
    rate: 30.0                        # publish rate [Hz]
    mode: walk                        # fixed | walk
    frame_id: arm_base_link           # header.frame_id (posture_controller accepts only arm_base_link)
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
