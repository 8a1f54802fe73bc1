"""Bags of the ROS system and what they show (ROS-free: reads and writes with ``rosbags``).

- ``bag``: ``BagWriter`` (rosbag2 MCAP, used by the recorder node) and ``read_bag`` /
  ``load_run`` (rosbags, or the ``mcap`` library for a bag that was not closed cleanly).
- ``metrics``: metrics recomputed from the recorded joint states with the arm model, checked
  against the controller's diagnostics topics; comparison of two runs.
- ``figures``: the paper's figures 2-4 from bags, plus joint plots and a posture GIF.
- ``log_bag``: an offline experiment log written as a bag (tests, benchmarks).
- ``cli``: ``lwa4 analyze BAG [BAG ...] [--out DIR]``.
"""
