"""The closest point of the whole arm to a person and the ISO/TS 15066 figures there
(docs/contact-safety.md).

Public API:
    ``BodyPoints``: the person as spheres (``body_points.py``, re-exported here).
    ``Contact``: the closest pair of one cycle and what follows from it (fields below);
    ``Contact.values`` is a float array in ``layout.CONTACT_NAMES`` order.
    ``ContactMonitor(model, body_model, controlled=None)``: ``evaluate(state, body_points) ->
    Contact``; ``controlled`` (a ``ControlledPrediction``: the controller's gains) adds the
    controller-aware prediction within its distance (``contact_motion.motion_factors``);
    ``link_names`` (tuple: ``Contact.link_index`` → link name), ``penetrations`` (count);
    ``pair_contact(state, link_index, body_index)`` (a given pair, after ``evaluate``),
    ``near_points(state, body_points, horizon)`` (every pair's closest point within a horizon),
    ``evaluate_at(state, link_index, local_point, body_points, body_index)`` (a given point),
    ``point_jacobian(q, joint_id, local_point)`` and ``pair_point_jacobian(q, link_index,
    body_index)`` (a point held in its link, and a pair's closest point, at another posture q).

Geometry: the arm is the URDF's collision geometry of the moving links (a pin.GeometryModel
built by Pinocchio's URDF parser; the fixed pedestal is left out: it cannot approach anyone),
meshes replaced by their convex hulls where the robot description asks for it
(``collision_meshes: convex_hull``: the distance to the hull is at most the mesh's);
each body point is a coal sphere fixed in the world. One C++ call per cycle,
``pin.computeDistances``, evaluates every pair arm link × body sphere and returns the closest;
the spheres' placements are written only when the person input changes. Coal reports a
signed distance: a negative one is a penetration, published as distance 0 and counted.

At the contact point p_c (held fixed in its link for the cycle; all in the base frame):
    u_c = unit(c − p_c), c the body sphere's centre (= unit(body point − p_c) outside the
          sphere, and still defined when penetrating);
    J_c = J_v − [p_c − o_k]× J_ω (3×n) [m/rad], from the Jacobian of link k's joint;
          columns of joints after k are zero;
    J̇_c = J̇_v − [ω × (p_c − o_k)]× J_ω − [p_c − o_k]× J̇_ω, ω = J_ω q̇ (the rate of a point
          fixed in the link);
    u̇_c = −(I − u_c u_cᵀ) J_c q̇ / ‖c − p_c‖ (the person taken at rest);
    v_c = u_cᵀ J_c q̇ [m/s] (> 0: approaching);
    m_R = 1/(u_cᵀ J_c M⁻¹ J_cᵀ u_c) [kg] (Khatib 1995; ∞ if p_c cannot move along u_c);
    v_max, F, F_T from the body region (``body_model.py``); speed_ratio = v_c/v_max (< 0
    while receding);
    F_clamp: the quasi-static (clamping) force the arm can press with at p_c along u_c under
    its effort limits, against the region's F_s (``clamping.py``).
Not a certified safety function: an estimate in simulation.
"""

from __future__ import annotations

import math

import coal
import numpy as np
import pinocchio as pin

from ...errors import InvalidInput
from ...interface import CONTACT_NAMES
from .body_model import BodyModel
from .body_points import BodyPoints
from .clamping import clamping_force
from .contact_motion import motion_factors
from .controlled_contact import ControlledPrediction
from ..numerics.jit import jit
from ..robot.joint_jacobians import joint_frames, joint_jacobians_into, support_rows
from ..robot.model import J_ROWS, JDOT_ROWS, M_ROW, ArmModel, ArmState

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
#: below this u_cᵀJ_cM⁻¹J_cᵀu_c [1/kg] the contact point cannot move along u_c: m_R = ∞
MIN_INVERSE_MASS = 1e-12


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


# Packed layout of ``Contact.packed`` (float64): first the kernel's published ``CONTACT_NAMES``
# values (up to ``speed_ratio``, then the clamping pair), then the rest of the pair; the
# Jacobian blocks (3×n, row-major) come last. ``Contact.values`` puts
# ``predicted_force_controlled`` (computed after the kernel) in its place between them.
N_PUBLISHED = CONTACT_NAMES.index("speed_ratio") + 1
(P_DISTANCE, P_LINK, P_REGION, P_CONTACT_POINT, P_BODY_POINT, P_REFLECTED_MASS, P_APPROACH_SPEED,
 P_PERMISSIBLE_SPEED, P_PREDICTED_FORCE, P_FORCE_LIMIT, P_SPEED_RATIO) = (0, 1, 2, 3, 6, 9, 10, 11, 12,
                                                                          13, 14)
P_CLAMPING_FORCE, P_CLAMPING_FORCE_LIMIT = 15, 16
(P_SIGNED_DISTANCE, P_BODY_INDEX, P_JOINT_ID) = (17, 18, 19)
P_DIRECTION, P_DIRECTION_RATE, P_BODY_CENTRE, P_LOCAL_POINT, P_JACOBIAN = 20, 23, 26, 29, 32
if (CONTACT_NAMES.index("predicted_force_controlled") != N_PUBLISHED
        or CONTACT_NAMES.index("clamping_force") != N_PUBLISHED + 1
        or len(CONTACT_NAMES) != P_SIGNED_DISTANCE + 1):
    raise ImportError(f"interface.CONTACT_NAMES has {len(CONTACT_NAMES)} names, the contact "
                      f"kernel publishes {P_SIGNED_DISTANCE} and predicted_force_controlled")


def packed_size(n: int) -> int:
    return P_JACOBIAN + 6 * n


def _block(start: int, size: int = 3) -> property:
    return property(lambda self: self.packed[start:start + size])


def _scalar(index: int, kind=float) -> property:
    return property(lambda self: kind(self.packed[index]))


class Contact:
    """The closest pair arm ↔ person of one cycle (base frame ``arm_base_link``; SI units).

    Attributes (views of ``packed``): distance [m, ≥ 0; 0 when penetrating],
    signed_distance [m, coal's; < 0: penetration depth], penetrating, link_index (into
    ``ContactMonitor.link_names``) and link_name, contact_point p_c and body_point [m] (on
    the arm's surface, on the person's sphere), body_index (row of the BodyPoints) and
    body_centre [m], direction u_c and direction_rate u̇_c [1/s], jacobian J_c and
    jacobian_rate J̇_c (3×n, m/rad, m/(rad·s)), joint_id (the Pinocchio joint of the link)
    and local_point (p_c in that joint's frame [m]), reflected_mass m_R [kg; inf if p_c cannot
    move along u_c], approach_speed v_c [m/s], permissible_speed v_max [m/s],
    predicted_force F [N] (the ISO/TS 15066 formula), force_limit F_T [N], speed_ratio
    v_c/v_max, clamping_force F_clamp [N; 0 where no static equilibrium exists, inf if no
    joint carries a force along u_c] and clamping_force_limit F_s [N] (``clamping.py``), region
    (name) and region_index (into ``BodyModel.names``);
    controlled_factor ≥ max(1, κ) and predicted_force_controlled = it·F [N] (κ with the motion
    terms, ``contact_motion.motion_factors``; 1 without it); permissible_speed is then the
    ISO one divided by the limit factor: min(v_max/κ, v*), v* the lowest speed whose peak
    passes F_T; 0 where the drift alone does (speed_ratio multiplied by it: ±∞ then).
    """

    __slots__ = ("packed", "link_name", "region", "_n", "controlled_factor")

    def __init__(self, packed: np.ndarray, link_name: str, region: str,
                 controlled_factor: float = 1.0):
        self.packed, self.link_name, self.region = packed, link_name, region
        self._n = (packed.shape[0] - P_JACOBIAN) // 6
        self.controlled_factor = controlled_factor

    distance = _scalar(P_DISTANCE)
    signed_distance = _scalar(P_SIGNED_DISTANCE)
    penetrating = property(lambda self: bool(self.packed[P_SIGNED_DISTANCE] < 0.0))
    link_index = _scalar(P_LINK, int)
    region_index = _scalar(P_REGION, int)
    body_index = _scalar(P_BODY_INDEX, int)
    joint_id = _scalar(P_JOINT_ID, int)
    contact_point = _block(P_CONTACT_POINT)
    body_point = _block(P_BODY_POINT)
    body_centre = _block(P_BODY_CENTRE)
    direction = _block(P_DIRECTION)
    direction_rate = _block(P_DIRECTION_RATE)
    local_point = _block(P_LOCAL_POINT)
    reflected_mass = _scalar(P_REFLECTED_MASS)
    approach_speed = _scalar(P_APPROACH_SPEED)
    permissible_speed = _scalar(P_PERMISSIBLE_SPEED)
    predicted_force = _scalar(P_PREDICTED_FORCE)
    force_limit = _scalar(P_FORCE_LIMIT)
    speed_ratio = _scalar(P_SPEED_RATIO)
    clamping_force = _scalar(P_CLAMPING_FORCE)
    clamping_force_limit = _scalar(P_CLAMPING_FORCE_LIMIT)
    jacobian = property(lambda self: self.packed[P_JACOBIAN:P_JACOBIAN + 3 * self._n].reshape(3, -1))
    jacobian_rate = property(lambda self: self.packed[P_JACOBIAN + 3 * self._n:].reshape(3, -1))

    @property
    def predicted_force_controlled(self) -> float:
        """κ·F [N]: the controller-aware peak force (= predicted_force when κ = 1)."""
        return self.controlled_factor * self.predicted_force

    @property
    def values(self) -> np.ndarray:
        """The published vector, in ``interface.CONTACT_NAMES`` order (a copy)."""
        packed = self.packed
        return np.concatenate((packed[:N_PUBLISHED], (self.predicted_force_controlled,),
                               packed[P_CLAMPING_FORCE:P_CLAMPING_FORCE_LIMIT + 1]))

    def __repr__(self) -> str:
        return (f"Contact({self.link_name} ↔ {self.region}: d={self.distance:.4f} m, "
                f"m_R={self.reflected_mass:.3f} kg, v_c={self.approach_speed:.4f} m/s, "
                f"v_max={self.permissible_speed:.4f} m/s)")


@jit
def contact_kernel(J6, J6dot, joint_placement, contact_point, body_point, centre, normal_in, state,
                   base, regions, region_index, link, body_index, joint_id, signed, gravity, effort,
                   controlled, mass_rate, tip_acceleration, with_force, out):
    """Fill ``out`` (``packed_size(n)``) at the contact point (see the module docstring);
    returns the force factor (``contact_motion.motion_factors``; 1 outside its distance; NaN
    within it unless ``with_force``: ``out`` is the same, one propagation cheaper).

    J6, J6dot: 6×n Jacobian of the link's joint and its time variation (world-aligned, at
    the joint origin); joint_placement: 4×4 homogeneous placement of the joint frame in the
    world (rotation [:3, :3], origin [:3, 3]); contact_point p_c, body_point, centre (the
    sphere's c) and normal_in (coal's): world frame [m]; state: ``ArmState.values``; base:
    4×3 base frame (as ``pack_state``); regions: (F_T [N], m_H [kg], k [N/m], F_s [N]) per
    body region, the contact's row ``region_index``; link, body_index, joint_id: the pair's indices; signed:
    coal's signed distance [m]; gravity: g(q) [N·m] and effort: τ_max [N·m] per joint (for
    F_clamp); controlled: (K_p [1/s²], K_v, K_N [1/s], distance [m]) of the controller-aware
    prediction within that distance (< 0: never; v_max divided by its limit factor, the force
    factor returned: ``contact_motion.motion_factors``); mass_rate: Ṁ = C + Cᵀ (n×n);
    tip_acceleration: the commanded ẍ_d [m/s²] in the base frame (the controller's q̈₀).
    """
    n = J6.shape[1]
    qd = state[M_ROW + 2 * n + 2]
    M_inv = state[M_ROW + n:M_ROW + 2 * n]
    r = np.empty(3)
    for c in range(3):
        r[c] = contact_point[c] - joint_placement[c, 3]
    omega = np.zeros(3)
    for j in range(n):
        for c in range(3):
            omega[c] += J6[3 + c, j] * qd[j]
    r_rate = np.empty(3)                      # ω × r: p_c fixed in the link
    for c in range(3):
        c1, c2 = (c + 1) % 3, (c + 2) % 3
        r_rate[c] = omega[c1] * r[c2] - omega[c2] * r[c1]
    J_w, J_w_rate = np.empty((3, n)), np.empty((3, n))
    for j in range(n):                        # J_v − r × J_ω (= J_v + J_ω × r), and its rate
        for c in range(3):
            c1, c2 = (c + 1) % 3, (c + 2) % 3
            J_w[c, j] = J6[c, j] + J6[3 + c1, j] * r[c2] - J6[3 + c2, j] * r[c1]
            J_w_rate[c, j] = (J6dot[c, j] + J6[3 + c1, j] * r_rate[c2] - J6[3 + c2, j] * r_rate[c1]
                              + J6dot[3 + c1, j] * r[c2] - J6dot[3 + c2, j] * r[c1])
    jac = out[P_JACOBIAN:P_JACOBIAN + 3 * n]
    jac_rate = out[P_JACOBIAN + 3 * n:P_JACOBIAN + 6 * n]
    for c in range(3):                        # to the base frame: Rᵀ·
        for j in range(n):
            total, total_rate = 0.0, 0.0
            for a in range(3):
                total += base[a, c] * J_w[a, j]
                total_rate += base[a, c] * J_w_rate[a, j]
            jac[c * n + j] = total
            jac_rate[c * n + j] = total_rate
    delta, normal = np.empty(3), np.empty(3)
    for c in range(3):
        dp, cp, bp, nm, lp = 0.0, 0.0, 0.0, 0.0, 0.0
        for a in range(3):
            dp += base[a, c] * (centre[a] - contact_point[a])
            cp += base[a, c] * (contact_point[a] - base[3, a])
            bp += base[a, c] * (body_point[a] - base[3, a])
            nm += base[a, c] * normal_in[a]
            lp += joint_placement[a, c] * r[a]
        delta[c], normal[c] = dp, nm
        out[P_CONTACT_POINT + c] = cp
        out[P_BODY_POINT + c] = bp
        out[P_LOCAL_POINT + c] = lp
        cc = 0.0
        for a in range(3):
            cc += base[a, c] * (centre[a] - base[3, a])
        out[P_BODY_CENTRE + c] = cc
    gap = math.sqrt(delta[0] ** 2 + delta[1] ** 2 + delta[2] ** 2)
    if gap <= 1e-9:   # the sphere's centre on the arm's surface: coal's normal (arm → person)
        delta = normal
        gap = max(math.sqrt(normal[0] ** 2 + normal[1] ** 2 + normal[2] ** 2), 1e-12)
    u = delta / gap
    speed = np.zeros(3)
    for c in range(3):
        for j in range(n):
            speed[c] += jac[c * n + j] * qd[j]
    v_c = u[0] * speed[0] + u[1] * speed[1] + u[2] * speed[2]
    w = np.zeros(n)
    for j in range(n):
        for c in range(3):
            w[j] += jac[c * n + j] * u[c]
    inverse_mass = 0.0
    for i in range(n):
        for j in range(n):
            inverse_mass += w[i] * M_inv[i, j] * w[j]
    m_R = 1.0 / inverse_mass if inverse_mass > MIN_INVERSE_MASS else math.inf
    force_limit, m_H, stiffness = regions[region_index, 0], regions[region_index, 1], regions[region_index, 2]
    mu = 1.0 / (1.0 / m_H + 1.0 / m_R)
    root = math.sqrt(mu * stiffness)
    v_max = force_limit / root
    for c in range(3):
        out[P_DIRECTION + c] = u[c]
        out[P_DIRECTION_RATE + c] = -(speed[c] - u[c] * v_c) / max(gap, 1e-9)
    out[P_DISTANCE] = max(signed, 0.0)
    out[P_SIGNED_DISTANCE] = signed
    out[P_LINK], out[P_REGION], out[P_BODY_INDEX], out[P_JOINT_ID] = (
        link, region_index, body_index, joint_id)
    out[P_REFLECTED_MASS] = m_R
    out[P_APPROACH_SPEED] = v_c
    out[P_PERMISSIBLE_SPEED] = v_max
    out[P_PREDICTED_FORCE] = v_c * root if v_c > 0.0 else 0.0
    out[P_FORCE_LIMIT] = force_limit
    out[P_SPEED_RATIO] = v_c / v_max
    out[P_CLAMPING_FORCE] = clamping_force(w, gravity, effort)
    out[P_CLAMPING_FORCE_LIMIT] = regions[region_index, 3]
    if not out[P_DISTANCE] <= controlled[3]:
        return 1.0
    factor, limit_factor = motion_factors(
        state[J_ROWS:J_ROWS + 3], state[JDOT_ROWS:JDOT_ROWS + 3], jac.reshape((3, n)),
        jac_rate.reshape((3, n)), u, M_inv, mass_rate, qd, tip_acceleration, m_H, stiffness,
        controlled[0], controlled[1], controlled[2], v_c, v_max, with_force)
    out[P_PERMISSIBLE_SPEED] /= limit_factor    # the governor reads this one (0: no speed is safe)
    out[P_SPEED_RATIO] = (out[P_SPEED_RATIO] * limit_factor if limit_factor < math.inf
                          else math.copysign(math.inf, v_c))   # v_c/0, never 0·∞ = NaN at rest
    return factor


class ContactMonitor:
    """Closest pair between the arm's collision geometry and a person, with m_R, v_c, v_max.

    Args:
        model: the arm model (its URDF supplies the collision geometry).
        body_model: the body regions (``load_body_model()``).
    """

    def __init__(self, model: ArmModel, body_model: BodyModel,
                 controlled: ControlledPrediction | None = None):
        self.model = model
        self.controlled = controlled                 # (the kernel's ``controlled``)
        self.body_model = body_model
        self._pin_model = model.model
        self._data = model.model.createData()     # own data: never disturbs ArmModel.state's
        self._point_data = model.model.createData()   # for point_jacobian at other postures
        try:
            arm = pin.buildGeomFromUrdf(model.model, str(model.urdf_path), pin.COLLISION,
                                        package_dirs=list(model.package_dirs))
        except Exception as exc:
            raise InvalidInput(f"cannot read the collision geometry of {model.urdf_path}: "
                               f"{' '.join(str(exc).split())}") from None
        links = model.collision_links
        self._arm_objects = [obj for obj in arm.geometryObjects if obj.parentJoint != 0 and (
            links is None or model.model.frames[obj.parentFrame].name in links)]
        if model.convex_meshes:     # a mesh's convex hull: distances ≤ the mesh's, ~100× faster
            for obj in self._arm_objects:
                if isinstance(obj.geometry, coal.BVHModelBase):
                    obj.geometry.buildConvexHull(True, "Qt")   # qhull: the true hull
                    obj.geometry = obj.geometry.convex
        if not self._arm_objects:
            raise InvalidInput(f"{model.urdf_path} has no <collision> geometry on a moving link")
        frames = model.model.frames
        names = []
        for obj in self._arm_objects:
            link = frames[obj.parentFrame].name
            if link not in names:
                names.append(link)
        self.link_names = tuple(names)
        self._object_link = [names.index(frames[obj.parentFrame].name) for obj in self._arm_objects]
        self._object_joint = [int(obj.parentJoint) for obj in self._arm_objects]
        self._R_base, self._p_base, self._base = model._R_base, model._p_base, model._base
        self._regions = np.array([(r.force_limit, r.mass, r.stiffness, r.max_force)
                                  for r in body_model.regions])
        self._effort = np.ascontiguousarray(model.limits.effort, dtype=float)
        # g(q) for F_clamp, once per state (the closest pair and its neighbours share it), in
        # own data: a plain Pinocchio call, the state's q being validated already
        self._gravity_data = model.model.createData()
        self._gravity = np.zeros(model.n)
        self._gravity_state = None
        self._mass_rate, self._mass_rate_state = np.zeros((model.n, model.n)), None
        self.tip_acceleration = np.zeros(3)   # ẍ_d [m/s²] of the motion terms (``command``)
        self._packed_size = packed_size(model.n)
        # views into _data (joint_jacobians.py): the joint Jacobians without a Python call each
        self._jacobians, self._joint_frames = (self._data.J, self._data.dJ), joint_frames(self._data)
        self._support = support_rows(model.model)
        self._joint_buffers = (np.empty((6, model.n)), np.empty((6, model.n)), np.empty((4, 4)))
        self.penetrations = 0
        self._points = self._evaluated = None   # the person; the state of the last ``evaluate``
        self._pairs_of = {}
        self._radii_key = None
        self._geometry = None

    def command(self, tip_acceleration) -> None:
        """The commanded tip acceleration ẍ_d [m/s²] (base frame) of the controller's
        q̈₀ = J⁺(ẍ_d − J̇q̇) − K_N N q̇ in the motion terms, until the next call (0 before;
        ``ControlSession`` writes ``tip_acceleration`` in place). Non-finite: 0."""
        values = np.asarray(tip_acceleration, dtype=float).reshape(3)
        self.tip_acceleration[:] = values if np.isfinite(values).all() else 0.0

    @property
    def controlled(self) -> ControlledPrediction | None:
        """The controller-aware prediction applied within its distance (None: none)."""
        return self._controlled_prediction

    @controlled.setter
    def controlled(self, prediction: ControlledPrediction | None) -> None:
        self._controlled_prediction = prediction
        self._controlled = (np.array([-1.0] * 4) if prediction is None else np.array(
            [prediction.kp, prediction.kv, prediction.kn, prediction.distance]))

    # --- person geometry ------------------------------------------------------------------
    def _build(self, body_points: BodyPoints) -> None:
        """A GeometryModel of the arm objects plus one sphere per body point, pairs arm × sphere."""
        geometry = pin.GeometryModel()
        for obj in self._arm_objects:
            geometry.addGeometryObject(obj.copy())
        n_arm = len(self._arm_objects)
        for i, radius in enumerate(body_points.radii):
            geometry.addGeometryObject(pin.GeometryObject(
                f"body_point_{i}", 0, 0, pin.SE3.Identity(), coal.Sphere(max(float(radius), 0.0))))
        pairs = []
        for a in range(n_arm):
            for s in range(len(body_points)):
                geometry.addCollisionPair(pin.CollisionPair(a, n_arm + s))
                pairs.append((a, s))
        self._geometry, self._geometry_data = geometry, pin.GeometryData(geometry)
        self._results = list(self._geometry_data.distanceResults)   # bound to it, not copies
        # the spheres' placements, by reference into the model (it is not resized after this):
        # a person update then writes 15 translations in ~4 µs instead of ~45 µs of SE3s
        self._sphere_placements = [geometry.geometryObjects[n_arm + s].placement
                                   for s in range(len(body_points))]
        self._moved_geometry_data = pin.GeometryData(geometry)   # for pair_point_jacobian
        self._pairs = pairs
        self._pairs_of = {}          # (link index, body index) -> pair indices
        for pair, (a, body) in enumerate(pairs):
            self._pairs_of.setdefault((self._object_link[a], body), []).append(pair)
        self._radii_key = tuple(body_points.radii.tolist())

    def place_person(self, body_points: BodyPoints) -> None:
        """Place ``body_points``' spheres now (``evaluate`` then finds them placed); for a caller
        that updates the person between two cycles (``ControlSession.offer_person``)."""
        self._set_person(body_points)

    def _set_person(self, body_points: BodyPoints) -> None:
        if body_points.same_as(self._points):
            return
        self._evaluated = None                      # the distances are the old spheres'
        unknown = [r for r in body_points.regions if r not in self.body_model.names]
        if unknown:
            raise InvalidInput(f"unknown body region {unknown[0]!r}; accepted: "
                               f"{', '.join(self.body_model.names)}")
        if self._radii_key != tuple(body_points.radii.tolist()):
            self._build(body_points)
        world = body_points.points @ self._R_base.T + self._p_base
        for placement, centre in zip(self._sphere_placements, world):
            placement.translation = centre          # rotation stays the identity
        self._world_centres = world
        self._region_indices = [self.body_model.index(r) for r in body_points.regions]
        self._points = body_points

    def point_jacobian(self, q, joint_id: int, local_point):
        """(p [m], J_p 3×n [m/rad]) in the base frame of the point ``local_point`` [m] fixed in
        the frame of Pinocchio joint ``joint_id``, at joint positions q [rad]."""
        pin.computeJointJacobians(self._pin_model, self._point_data, np.asarray(q, dtype=float))
        return self._moved_point_jacobian(joint_id, self._point_data.oMi[joint_id].act(
            np.asarray(local_point, dtype=float)))

    def pair_point_jacobian(self, q, link_index: int, body_index: int):
        """(p [m], J_p 3×n [m/rad]) in the base frame of the closest point of link
        ``link_index`` to body point ``body_index`` at joint positions q [rad], found anew by coal
        at q: the contact point as it slides over the link's surface while the arm moves (for
        rates along the motion). Own Pinocchio and geometry data: the distances of the last
        ``evaluate`` (``pair_contact``) are left as they were."""
        pairs = self._pairs_of.get((link_index, body_index))
        if not pairs:
            raise InvalidInput(f"no collision pair for link {link_index} and body point {body_index}")
        model, data, geometry_data = self._pin_model, self._point_data, self._moved_geometry_data
        pin.computeJointJacobians(model, data, np.asarray(q, dtype=float))
        pin.updateGeometryPlacements(model, data, self._geometry, geometry_data)
        results = [pin.computeDistance(self._geometry, geometry_data, pair) for pair in pairs]
        best = min(range(len(pairs)), key=lambda i: results[i].min_distance)
        joint_id = self._object_joint[self._pairs[pairs[best]][0]]
        return self._moved_point_jacobian(joint_id, results[best].getNearestPoint1())

    def _moved_point_jacobian(self, joint_id: int, p):
        """(p, J_p) in the base frame for a world point p of joint ``joint_id``'s link, from the
        joint Jacobians in ``_point_data``."""
        model, data, R = self._pin_model, self._point_data, self._R_base
        placement = data.oMi[joint_id]
        J6 = pin.getJointJacobian(model, data, joint_id, _LWA)
        J = J6[:3] - _skew(p - placement.translation) @ J6[3:]
        return R.T @ (p - self._p_base), R.T @ J

    # --- one cycle ------------------------------------------------------------------------
    def evaluate(self, state: ArmState, body_points: BodyPoints) -> Contact:
        """The closest pair at ``state`` (with dynamics: m_R needs M⁻¹) to ``body_points``."""
        if not isinstance(body_points, BodyPoints):
            raise InvalidInput(f"body_points must be a BodyPoints, got {type(body_points).__name__}")
        if not state.has_dynamics:
            raise InvalidInput("the contact monitor needs a state with dynamics (M⁻¹ for m_R)")
        self._set_person(body_points)
        model, data = self._pin_model, self._data
        pin.computeJointJacobiansTimeVariation(model, data, state.q, state.qd)
        pin.updateGeometryPlacements(model, data, self._geometry, self._geometry_data)
        pair = pin.computeDistances(self._geometry, self._geometry_data)
        self._evaluated = state
        result = self._results[pair]
        arm_index, body_index = self._pairs[pair]
        signed = result.min_distance
        if signed < 0.0:
            self.penetrations += 1
        return self._pack(state, self._object_joint[arm_index], self._object_link[arm_index],
                          body_index, signed, result)

    def link_pair(self, link_index: int, body_index: int) -> int:
        """The index of the closest pair between link ``link_index`` and body point
        ``body_index`` by the distances of the last ``evaluate``, or -1 when the link has no
        collision pair (``pair_contact``'s choice; the governor's rows, constraint_rows.py)."""
        pairs = self._pairs_of.get((link_index, body_index))
        if not pairs:
            return -1
        if len(pairs) == 1:
            return pairs[0]
        results = self._results
        return min(pairs, key=lambda pair: results[pair].min_distance)

    def body_pair(self, body_index: int) -> int:
        """The index of body point ``body_index``'s closest pair (a valid index): the arm
        object with the smallest distance, then its link's closest pair (``link_pair``)."""
        results, bodies = self._results, len(self._points)
        best_arm, best = 0, results[body_index].min_distance  # pair index = arm object · bodies + body
        for arm in range(1, len(self._arm_objects)):
            distance = results[arm * bodies + body_index].min_distance
            if distance < best:
                best_arm, best = arm, distance
        return self.link_pair(self._object_link[best_arm], body_index)

    def pair_contact(self, state: ArmState, link_index: int, body_index: int) -> Contact:
        """The closest pair between link ``link_index`` and body point ``body_index`` — not
        necessarily the overall closest — from the distances of the last ``evaluate`` (call
        it first for the same ``state``; no new geometry query)."""
        pair = self.link_pair(link_index, body_index)
        if pair < 0:
            raise InvalidInput(f"no collision pair for link {link_index} and body point {body_index}")
        result = self._results[pair]
        return self._pack(state, self._object_joint[self._pairs[pair][0]], link_index, body_index,
                          result.min_distance, result)

    def near_points(self, state: ArmState, body_points: BodyPoints, horizon: float) -> list:
        """The closest point of every pair link × body point within ``horizon`` [m], as
        ``pair_contact`` finds it but without its figures: (link index, body index, Pinocchio
        joint id, distance [m], p_c in the world frame [m]) each. From the distances of the last
        ``evaluate`` if it was for this ``state`` and these ``body_points``, else evaluated now."""
        if self._evaluated is not state or not body_points.same_as(self._points):
            self.evaluate(state, body_points)
        # the held results (``_build``): reading them costs a third of iterating the vector's
        results, near = [(r.min_distance, r) for r in self._results], []
        for (link, body), pairs in self._pairs_of.items():
            best = pairs[0] if len(pairs) == 1 else min(pairs, key=lambda p: results[p][0])
            signed, result = results[best]
            if max(signed, 0.0) <= horizon:
                near.append((link, body, self._object_joint[self._pairs[best][0]], max(signed, 0.0),
                             result.getNearestPoint1()))
        return near

    def body_contact(self, state: ArmState, body_index: int) -> Contact:
        """The closest pair between the arm and body point ``body_index`` — the closest pair
        of that body point, not necessarily the overall closest — from the distances of the
        last ``evaluate`` (call it first for the same ``state``; no new geometry query)."""
        bodies = len(self._points)
        if not 0 <= body_index < bodies:
            raise InvalidInput(f"no body point {body_index} (the person has {bodies})")
        pair = self.body_pair(body_index)
        result = self._results[pair]
        return self._pack(state, self._object_joint[self._pairs[pair][0]],
                          self._object_link[self._pairs[pair][0]], body_index, result.min_distance,
                          result)

    def next_closest_links(self, body_index: int, exclude: int, count: int = 2) -> list:
        """The ``count`` links but ``exclude`` closest to body point ``body_index`` (a valid
        index), closest first, from the last ``evaluate``: those the closest pair switches to."""
        results, bodies, best = self._results, len(self._points), {}
        for arm, link in enumerate(self._object_link):   # pair index = arm object · bodies + body
            distance = results[arm * bodies + body_index].min_distance
            if link != exclude and distance < best.get(link, math.inf):
                best[link] = distance
        return sorted(best, key=best.__getitem__)[:count]

    def evaluate_at(self, state: ArmState, link_index: int, local_point, body_points: BodyPoints,
                    body_index: int) -> Contact:
        """The figures at a given arm point instead of the closest one: ``local_point`` [m] fixed
        in the frame of link ``link_index``'s joint, toward body point ``body_index``
        (distance = ‖c − p‖ − radius, unsigned geometry: no surface query)."""
        if not state.has_dynamics:
            raise InvalidInput("the contact monitor needs a state with dynamics (M⁻¹ for m_R)")
        self._set_person(body_points)
        model, data = self._pin_model, self._data
        pin.computeJointJacobiansTimeVariation(model, data, state.q, state.qd)
        joint_id = self._object_joint[self._object_link.index(link_index)]
        p = data.oMi[joint_id].act(np.asarray(local_point, dtype=float))
        centre = self._world_centres[body_index]
        gap = float(np.linalg.norm(centre - p))
        radius = float(body_points.radii[body_index])
        surface = centre + (p - centre) * (radius / gap) if gap > 0 else centre
        normal = (centre - p) / gap if gap > 0 else np.array([0.0, 0.0, 1.0])
        return self._pack(state, joint_id, link_index, body_index, gap - radius, (p, surface, normal))

    def state_terms(self, state: ArmState, signed: float) -> None:
        """Once per state: g(q) (F_clamp) and, for a pair ``signed`` [m] within the controlled
        prediction's distance, Ṁ = C + Cᵀ (κ's motion terms)."""
        if self._gravity_state is not state:
            self._gravity[:] = pin.computeGeneralizedGravity(self._pin_model, self._gravity_data,
                                                             state.q)
            self._gravity_state = state
        if self._mass_rate_state is not state and signed <= self._controlled[3]:
            C = pin.computeCoriolisMatrix(self._pin_model, self._gravity_data, state.q, state.qd)
            self._mass_rate, self._mass_rate_state = C + C.T, state

    def _pack(self, state: ArmState, joint_id: int, link: int, body_index: int, signed: float,
              points) -> Contact:
        """Run ``contact_kernel`` for ``points`` (world frame): coal's DistanceResult of the
        pair, or (contact point, body point, normal) arrays."""
        region_index = self._region_indices[body_index]
        self.state_terms(state, signed)
        if isinstance(points, tuple):
            contact_point, body_point, normal = points
        else:       # the pair's DistanceResult (world frame)
            contact_point, body_point, normal = (points.getNearestPoint1(), points.getNearestPoint2(),
                                                 points.normal)
        packed, (J6, J6dot, placement) = np.empty(self._packed_size), self._joint_buffers
        joint_jacobians_into(*self._jacobians, self._support[joint_id], *self._joint_frames[joint_id],
                             J6, J6dot, placement)     # Pinocchio's getJointJacobian…, bit for bit
        factor = contact_kernel(J6, J6dot, placement, contact_point, body_point,
                                self._world_centres[body_index], normal, state.values, self._base,
                                self._regions, region_index, link, body_index, joint_id,
                                float(signed), self._gravity, self._effort, self._controlled,
                                self._mass_rate, self.tip_acceleration, True, packed)
        region = self.body_model.regions[region_index]
        return Contact(packed, self.link_names[link], region.name, factor)
