"""Thin rclpy nodes around the ROS-free core: sim_arm, posture_controller, human_publisher,
recorder. Shared helpers (parameters, the startup-error rule, main wrapper, stamps, the
``state_stamp:`` command label, QoS profiles, topic names) live in ``nodes.common``."""
