"""Stress cases: collisions outside the prediction's assumptions, run with the prediction left
as it is (reported, not tuned; docs/contact-validation.md lists the expected direction).

Each is a nominal case with one thing changed in the simulation only:
    - ``sticking``: the skin does not slip (tangential spring k at the contact point); it acts
      only where the arm slides, i.e. in the oblique cases;
    - ``free_body``: the body part a free 6-DoF body instead of one slide joint (the force acts
      through its centre of mass, along n);
    - ``armature``: every joint with rotor inertia ``ARMATURE`` [kg·m²] (the predictor's M has
      none): a larger reflected mass;
    - ``joint_damping``: viscous joint friction ``JOINT_DAMPING`` [N·m·s/rad]: the arm slows;
    - ``welded``: the body part clamped (welded to the world: m_H → ∞, μ → m_R), which the
      transient model with the region's m_H does not describe (ISO/TS 15066 treats clamping
      as quasi-static contact, limit F_s).
"""

from __future__ import annotations

from dataclasses import replace

#: kg·m² per joint: a geared drive's rotor inertia seen at the joint (order of an LWA4D
#: module's motor inertia × gear ratio²; an estimate, not the arm's datum)
ARMATURE = 0.05
#: N·m·s/rad per joint (an estimate of a harmonic drive's viscous friction)
JOINT_DAMPING = 2.0

STRESS = {
    "sticking": {"sticking": True},
    "free_body": {"body": "free"},
    "armature": {"armature": ARMATURE},
    "joint_damping": {"joint_damping": JOINT_DAMPING},
    "welded": {"body": "welded"},
}
#: the direction each stress is expected to move F_sim/F_pred (docs/contact-validation.md)
EXPECTED = {
    "sticking": "either way, only oblique: the tangential force couples into the normal one "
                "through the arm's inertia",
    "free_body": "none: the force acts through the body part's centre of mass",
    "armature": "up (non-conservative): the rotors add to the reflected mass",
    "joint_damping": "free arm: down (conservative), friction slows the arm; under the "
                     "controller either way: its feedback works against the friction it does not know",
    "welded": "up (non-conservative): a clamped part has no m_H to recoil",
}


def stress_cases(cases, per_stress: int) -> list:
    """``per_stress`` variants of each stress from the first cases of ``cases`` (the oblique
    ones for ``sticking``: head-on contacts do not slide)."""
    variants = []
    for name, change in STRESS.items():
        pool = [c for c in cases if c.oblique_deg > 0] if name == "sticking" else list(cases)
        for case in pool[:per_stress]:
            variants.append(replace(case, collision=replace(case.collision, **change), case=name))
    return variants
