"""The person as the contact monitor sees them: the latest valid body points, and whether
they are fresh (docs/contact-safety.md "The person"; docs/faults.md).

Two inputs, each validated like the human position of ``force_direction.py`` (finite, no
coordinate beyond 1 km; else rejected with a reason and the previous input kept):

- a single point (``/human/position``): one sphere of ``human_radius`` [m] in region
  ``human_body_region``;
- several body points (``/human/body_points``, positions only): one sphere per row, regions
  and radii from ``body_point_regions`` / ``body_point_radii`` (a row count that does not
  match is rejected), or a ``BodyPoints`` with its own regions and radii.

``current(t)`` gives the spheres of every input received within ``human_timeout`` [s] (both
inputs together if both are fresh) and the status: ``NO_PERSON`` (none ever received),
``PERSON_FRESH`` or ``PERSON_STALE`` (seen before, nothing valid within the timeout). A stale
person is not evaluated (no contact); what to do then (e.g. slow down) is the caller's rule:
missing data must never make the arm faster.
"""

from __future__ import annotations

import math

import numpy as np

from ...errors import InvalidInput
from .contact import BodyPoints
from ..control.force_direction import PersonCheck

NO_PERSON, PERSON_FRESH, PERSON_STALE = "none", "fresh", "stale"


class PersonInput:
    """Latest valid person input (body points in the base frame [m], times [s])."""

    def __init__(self, human_timeout: float, human_body_region: str, human_radius: float,
                 body_point_regions, body_point_radii, known_regions=None):
        self.configure(human_timeout, human_body_region, human_radius, body_point_regions,
                       body_point_radii, known_regions)
        self._point, self._point_time = None, -math.inf
        self._points, self._points_time = None, -math.inf
        self._combined, self._combined_key = None, None
        self.rejected = {"point": 0, "body_points": 0}
        self.seen = False

    def configure(self, human_timeout: float, human_body_region: str, human_radius: float,
                  body_point_regions, body_point_radii, known_regions=None) -> None:
        """New settings (runtime parameters). Inputs already received keep their regions and
        radii until the next message; whether a person was ever seen is kept.
        ``known_regions``: the body model's names; a ``BodyPoints`` with another region is
        rejected (None: not checked here)."""
        self.known_regions = None if known_regions is None else frozenset(known_regions)
        if not (math.isfinite(human_timeout) and human_timeout > 0):
            raise InvalidInput(f"human_timeout must be > 0 s, got {human_timeout}")
        self.human_timeout = float(human_timeout)
        self.human_body_region, self.human_radius = str(human_body_region), float(human_radius)
        self.body_point_regions = tuple(body_point_regions)
        self.body_point_radii = tuple(float(r) for r in body_point_radii)

    def offer_point(self, position, time: float) -> PersonCheck:
        """One body point (a PointStamped's position) measured at ``time``."""
        last = self._point
        if (last is not None and type(position) is np.ndarray and position.shape == (3,)
                and np.array_equal(position, last.points[0]) and last.regions[0] == self.human_body_region
                and last.radii[0] == self.human_radius):
            self._point_time = float(time)   # the same point again: keep its spheres
            return PersonCheck(True)
        try:
            points = BodyPoints.single(position, self.human_radius, self.human_body_region)
        except InvalidInput as exc:
            self.rejected["point"] += 1
            return PersonCheck(False, f"human position rejected: {exc}")
        self._point, self._point_time, self.seen = points, float(time), True
        return PersonCheck(True)

    def offer_body_points(self, body_points, time: float) -> PersonCheck:
        """Several body points: a ``BodyPoints``, or an (N, 3) array [m] whose rows take the
        configured ``body_point_regions`` / ``body_point_radii``."""
        try:
            if not isinstance(body_points, BodyPoints):
                rows = np.asarray(body_points, dtype=float)
                if rows.ndim != 2 or rows.shape[1] != 3:
                    raise InvalidInput(f"body points must be N×3 positions, got shape {rows.shape}")
                if rows.shape[0] != len(self.body_point_regions):
                    raise InvalidInput(f"{rows.shape[0]} body points but body_point_regions has "
                                       f"{len(self.body_point_regions)} entries")
                body_points = BodyPoints(rows, self.body_point_radii, self.body_point_regions)
            unknown = ([] if self.known_regions is None else
                       [r for r in body_points.regions if r not in self.known_regions])
            if unknown:
                raise InvalidInput(f"unknown body region {unknown[0]!r}")
        except (InvalidInput, TypeError, ValueError) as exc:
            self.rejected["body_points"] += 1
            return PersonCheck(False, f"body points rejected: {exc}")
        self._points, self._points_time, self.seen = body_points, float(time), True
        return PersonCheck(True)

    def current(self, time: float):
        """(BodyPoints or None, status) at ``time`` [s]: the inputs younger than the timeout."""
        fresh = [p for p, t in ((self._point, self._point_time), (self._points, self._points_time))
                 if p is not None and time - t <= self.human_timeout]
        if not fresh:
            return None, (PERSON_STALE if self.seen else NO_PERSON)
        if len(fresh) == 1:
            return fresh[0], PERSON_FRESH
        key = self._combined_key
        if key is None or key[0] is not fresh[0] or key[1] is not fresh[1]:
            # concatenate once per new input, not per cycle
            self._combined = BodyPoints(np.vstack([p.points for p in fresh]),
                                        np.concatenate([p.radii for p in fresh]),
                                        fresh[0].regions + fresh[1].regions)
            self._combined_key = (fresh[0], fresh[1])
        return self._combined, PERSON_FRESH
