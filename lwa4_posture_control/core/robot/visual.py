"""Geometry of the controller's RViz markers (ROS-free; the node only fills messages).

Force ellipsoid (Chiu 1988): the tip forces F producible with unit joint-torque norm,
‖τ‖ = ‖JᵀF‖ ≤ 1, fill the ellipsoid Fᵀ(JJᵀ)F ≤ 1. Its principal axes are the eigenvectors
v_i of JJᵀ (3×3, base frame) with semi-axes 1/√λ_i [1/m] (λ_i the eigenvalues [m²]). Along
any unit u the ellipsoid's radius is the force transmission ratio φ(u) = (uᵀJJᵀu)^(−1/2);
when u is an eigenvector that radius is the semi-axis itself. A posture that minimises the
force the arm can exert toward a person shrinks the ellipsoid along u.

Display scale: a semi-axis s [1/m] is drawn as ``scale``·s metres (default 0.02 m² so the
LWA4D's rest posture gives an ellipsoid of about 0.4 × 0.07 × 0.05 m), each full axis clipped
to [``min_diameter``, ``max_diameter``] so that a near-singular posture (λ → 0, s → ∞) stays
drawable. The same fixed scale is used for every posture, so sizes compare across time and runs.

Contact marker (``contact_marker``): a line from the closest point on the arm to the nearest
point on the person, coloured by the speed ratio r = v_c/v_max (ISO/TS 15066 transient
contact, docs/contact-safety.md): green (0, 1, 0) at r ≤ 0, yellow (1, 1, 0) at r = ½,
red (1, 0, 0) at r ≥ 1, linear in between (``speed_ratio_color``; grey for a NaN r),
and a text above the line's midpoint with the body region and v_max.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...errors import InvalidInput
from ...interface import CONTACT_NAMES
from .model import as_vector

ELLIPSOID_SCALE = 0.02      # m of display per 1/m of semi-axis
MIN_DIAMETER = 0.01         # m
MAX_DIAMETER = 0.6          # m


@dataclass(frozen=True)
class ForceEllipsoid:
    """Principal semi-axes [1/m] (ascending λ, so descending semi-axis) and axes (columns of a
    right-handed rotation matrix, base frame)."""

    semi_axes: np.ndarray       # 1/√λ_i [1/m], inf where λ_i ≤ 0
    axes: np.ndarray            # 3×3, column i = unit eigenvector of λ_i
    eigenvalues: np.ndarray     # λ_i of JJᵀ [m²], ascending

    def radius_along(self, u) -> float:
        """Radius of the ellipsoid along unit u: φ(u) = (uᵀJJᵀu)^(−1/2) [1/m]."""
        u = as_vector(u, 3, "u")
        u = u / np.linalg.norm(u)
        c = self.axes.T @ u
        measure = float(c @ (self.eigenvalues * c))
        return 1.0 / math.sqrt(measure) if measure > 0 else math.inf

    def display_diameters(self, scale: float = ELLIPSOID_SCALE, min_diameter: float = MIN_DIAMETER,
                          max_diameter: float = MAX_DIAMETER) -> np.ndarray:
        """Full axis lengths [m] for a SPHERE marker's scale (x, y, z along ``axes`` columns)."""
        d = 2.0 * scale * np.minimum(self.semi_axes, 1e12)
        return np.clip(d, min_diameter, max_diameter)

    def quaternion(self) -> np.ndarray:
        """(x, y, z, w) orientation of the marker: local axes x, y, z = ``axes`` columns."""
        return rotation_to_quaternion(self.axes)


def force_ellipsoid(J) -> ForceEllipsoid:
    """The force ellipsoid Fᵀ(JJᵀ)F = 1 of a 3×n translational Jacobian J [m/rad]."""
    J = np.asarray(J, dtype=float)
    if J.ndim != 2 or J.shape[0] != 3 or not np.all(np.isfinite(J)):
        raise InvalidInput(f"J must be a finite 3×n matrix, got shape {J.shape}")
    eigenvalues, vectors = np.linalg.eigh(J @ J.T)
    if np.linalg.det(vectors) < 0:  # right-handed, so it is a rotation
        vectors[:, 2] = -vectors[:, 2]
    eigenvalues = np.maximum(eigenvalues, 0.0)
    with np.errstate(divide="ignore"):
        semi_axes = np.where(eigenvalues > 0, 1.0 / np.sqrt(eigenvalues), np.inf)
    return ForceEllipsoid(semi_axes, vectors, eigenvalues)


def rotation_to_quaternion(R) -> np.ndarray:
    """Unit quaternion (x, y, z, w) of a rotation matrix (Shepperd's method), w ≥ 0."""
    R = np.asarray(R, dtype=float)
    trace = R[0, 0] + R[1, 1] + R[2, 2]
    if trace > 0:
        s = 2.0 * math.sqrt(1.0 + trace)
        q = [(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, 0.25 * s]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(max(1.0 + R[i, i] - R[j, j] - R[k, k], 1e-300))
        q = [0.0, 0.0, 0.0, (R[k, j] - R[j, k]) / s]
        q[i] = 0.25 * s
        q[j] = (R[j, i] + R[i, j]) / s
        q[k] = (R[k, i] + R[i, k]) / s
    q = np.asarray(q)
    q /= np.linalg.norm(q)
    return -q if q[3] < 0 else q


def direction_arrow(tip, u, length: float = 0.2):
    """Start and end [m] of an arrow of ``length`` [m] from the tip along unit u."""
    tip = as_vector(tip, 3, "tip")
    u = as_vector(u, 3, "u")
    return tip, tip + length * u / np.linalg.norm(u)


def sample_path(trajectory, samples: int = 200, horizon: float = 60.0) -> np.ndarray:
    """``samples`` points [m] of x_d(t) over the trajectory's duration (capped at ``horizon``
    s for endless ones), for drawing the desired path once."""
    duration = float(getattr(trajectory, "duration", horizon))
    duration = horizon if not math.isfinite(duration) or duration <= 0 else duration
    times = np.linspace(0.0, duration, int(samples))
    return np.array([trajectory.sample(t)[0] for t in times])


# --------------------------------------------------------------------------- contact marker

TEXT_LIFT = 0.08            # m above the contact line's midpoint
UNKNOWN_COLOR = (0.5, 0.5, 0.5)
_CONTACT = {name: i for i, name in enumerate(CONTACT_NAMES)}


def speed_ratio_color(ratio: float) -> tuple:
    """(r, g, b) in [0, 1]: green at ratio ≤ 0 → yellow at 0.5 → red at ≥ 1, ∞ included (v_max
    = 0: no speed is safe; −∞ receding, green); grey for NaN."""
    if math.isnan(ratio):
        return UNKNOWN_COLOR
    x = min(max(float(ratio), 0.0), 1.0)
    return (min(1.0, 2.0 * x), min(1.0, 2.0 * (1.0 - x)), 0.0)


@dataclass(frozen=True)
class ContactMarker:
    """Geometry of the contact marker: line ``start`` (on the arm) → ``end`` (on the person)
    [m], its ``color`` (r, g, b), and ``text`` drawn at ``text_position`` [m]."""

    start: np.ndarray
    end: np.ndarray
    color: tuple
    text: str
    text_position: np.ndarray


def contact_marker(values, region_names) -> ContactMarker:
    """The marker of one contact evaluation: ``values`` in ``layout.CONTACT_NAMES`` order (what
    /posture_controller/contact carries), ``region_names`` the body model's regions (the
    ``body_region`` value indexes them)."""
    v = np.asarray(values, dtype=float)
    if v.shape != (len(CONTACT_NAMES),):
        raise InvalidInput(f"contact values must have {len(CONTACT_NAMES)} entries "
                           f"(layout.CONTACT_NAMES), got shape {v.shape}")
    start = v[_CONTACT["contact_point_x"]:_CONTACT["contact_point_z"] + 1].copy()
    end = v[_CONTACT["body_point_x"]:_CONTACT["body_point_z"] + 1].copy()
    if not (np.all(np.isfinite(start)) and np.all(np.isfinite(end))):
        raise InvalidInput("contact points must be finite")
    index = v[_CONTACT["body_region"]]
    names = list(region_names)
    region = (names[int(index)] if math.isfinite(index) and 0 <= int(index) < len(names)
              and index == int(index) else "unknown region")
    v_max, ratio = v[_CONTACT["permissible_speed"]], v[_CONTACT["speed_ratio"]]
    text = (f"{region}: v_max {v_max:.2f} m/s, v_c/v_max {ratio:.2f}, "
            f"d {v[_CONTACT['distance']]:.3f} m")
    lift = np.array([0.0, 0.0, TEXT_LIFT])
    return ContactMarker(start, end, speed_ratio_color(ratio), text, 0.5 * (start + end) + lift)
