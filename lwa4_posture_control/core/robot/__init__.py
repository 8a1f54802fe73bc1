"""The arm: its Pinocchio model and per-cycle state snapshot, joint limits, the rigid-body
simulator, link placements and the geometry of the markers."""
