"""ROS-free core: model, objectives, controller, trajectory, simulator, experiment runner.

Nothing in this package imports rclpy; the nodes in ``lwa4_posture_control.nodes`` wrap it.
"""
