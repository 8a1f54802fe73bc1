"""The self-motion posture controller (paper eq. (2)–(4)): the control law, its objectives, the
force direction toward the person, the desired trajectory, the configuration and the per-cycle
session that the node and the offline runner share."""
