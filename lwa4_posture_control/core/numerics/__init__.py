"""Numerics of the per-cycle kernels: the compiler (``jit``), small dense linear algebra and the
damped pseudo-inverse with its time derivative and the null-space projector."""
