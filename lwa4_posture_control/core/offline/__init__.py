"""Offline runs: the closed loop controller ↔ simulator in one process, the run metrics, and the
warm-up that compiles every kernel once."""
