"""One control cycle's result: ``ControlOutput``, read from one packed array.

The controller's kernel (controller.py) writes every number of a cycle into one float64
array, ``ControlOutput.values``, laid out by ``output_layout(n)``: the n-vectors, then the
3-vectors, then the scalars. The fields are views of (or floats from) that array, so a cycle
costs one allocation and a logger can copy a whole cycle as one row.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

VECTOR_FIELDS = ("tau", "tau_unsaturated", "saturated", "subtask_error", "null_space_acceleration",
                 "subtask_vector", "q", "qd")
TASK_FIELDS = ("x", "x_desired", "tip_error", "u")
SCALAR_FIELDS = ("objective", "force_measure", "force_transmission_ratio", "effective_mass",
                 "sigma_min", "damping_squared", "null_space_scale", "task_exceeds_speed_limit",
                 "tip_error_norm", "subtask_error_norm", "saturated_count")
# block and scalar indices, for the kernel that writes ``values``
(V_TAU, V_TAU_RAW, V_SATURATED, V_E_N, V_THETA_DDOT_N, V_G, V_Q, V_QD) = range(len(VECTOR_FIELDS))
(T_X, T_X_D, T_E, T_U) = range(len(TASK_FIELDS))
(S_OBJECTIVE, S_FORCE_MEASURE, S_PHI, S_EFFECTIVE_MASS, S_SIGMA_MIN, S_LAMBDA2, S_SCALE, S_TOO_FAST,
 S_E_NORM, S_E_N_NORM, S_SATURATED_COUNT) = range(len(SCALAR_FIELDS))
TASK_START = len(VECTOR_FIELDS)                  # × n
SCALARS_START = 3 * len(TASK_FIELDS)             # + TASK_START × n


@lru_cache(maxsize=8)
def output_layout(n: int) -> dict:
    """{field: slice or index} into ``ControlOutput.values`` for an n-joint arm (for loggers)."""
    layout = {name: slice(i * n, (i + 1) * n) for i, name in enumerate(VECTOR_FIELDS)}
    base = len(VECTOR_FIELDS) * n
    layout.update({name: slice(base + 3 * i, base + 3 * i + 3) for i, name in enumerate(TASK_FIELDS)})
    base += 3 * len(TASK_FIELDS)
    layout.update({name: base + i for i, name in enumerate(SCALAR_FIELDS)})
    layout["size"] = base + len(SCALAR_FIELDS)
    return layout


class _Vector:
    """A vector field of ControlOutput: a view of its ``values``."""

    __slots__ = ("name",)

    def __set_name__(self, owner, name):
        self.name = name

    def __get__(self, obj, owner=None):
        return self if obj is None else obj.values[obj._layout[self.name]]


class _Scalar(_Vector):
    __slots__ = ()

    def __get__(self, obj, owner=None):
        return self if obj is None else float(obj.values[obj._layout[self.name]])


class ControlOutput:
    """One control cycle's torque and diagnostics (all in the base frame, SI units).

    The fields are read from one packed array ``values`` (layout: ``output_layout(n)``);
    vector fields are views of it, so a logger can also copy ``values`` whole.
    """

    __slots__ = ("values", "_layout")

    tau = _Vector()                      # applied command after saturation [N·m]
    tau_unsaturated = _Vector()          # eq. (2) before saturation [N·m]
    x = _Vector()                        # tip position [m]
    x_desired = _Vector()                # desired tip position [m]
    tip_error = _Vector()                # e = x_d − x [m]
    subtask_error = _Vector()            # ė_N = N g − N q̇ [rad/s]
    null_space_acceleration = _Vector()  # θ̈_N [rad/s²]
    subtask_vector = _Vector()           # g [rad/s]
    u = _Vector()                        # unit force direction
    objective = _Scalar()                # f(q; u) of the active objective
    force_measure = _Scalar()            # uᵀJJᵀu [m²]
    force_transmission_ratio = _Scalar()  # φ = (uᵀJJᵀu)^(−1/2) [1/m]
    effective_mass = _Scalar()           # m_u = 1/(uᵀJM⁻¹Jᵀu) [kg]
    sigma_min = _Scalar()                # smallest singular value of J [m]
    damping_squared = _Scalar()          # λ² used in J⁺ [m²]
    null_space_scale = _Scalar()         # s applied to N g for the speed limits (limits.py)
    tip_error_norm = _Scalar()           # ‖e‖ [m]
    subtask_error_norm = _Scalar()       # ‖ė_N‖ [rad/s]

    def __init__(self, values: np.ndarray, layout: dict):
        self.values = values
        self._layout = layout

    @property
    def saturated(self) -> np.ndarray:
        """bool per joint: |eq. (2) torque| above the effort limit."""
        return self.values[self._layout["saturated"]] != 0.0

    @property
    def task_exceeds_speed_limit(self) -> bool:
        """The main task alone needs more than f·q̇_max (limits.py)."""
        return bool(self.values[self._layout["task_exceeds_speed_limit"]] != 0.0)

    def __repr__(self):
        return f"ControlOutput(tau={self.tau!r}, tip_error_norm={self.tip_error_norm:.3g})"
