"""Thin rclpy nodes around the ROS-free core: sim_arm, posture_controller, human_publisher,
recorder, foxglove_server. Shared by them: ``parameters`` (a schema declared on rclpy, the
start-up error rule), ``spin`` (the process's main wrapper and spin loop), ``qos``, ``stamps``
(stamps and the ``state_stamp:`` command label); topic names come from ``interface``."""
