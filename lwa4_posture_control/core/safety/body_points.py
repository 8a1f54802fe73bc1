"""The person as spheres for the contact monitor: ``BodyPoints(points, radii, regions)``.

Centres (N, 3) [m] in ``arm_base_link``, radii (N,) [m], region names of
``config/body_model.yaml``; checked on construction (finite, |coordinate| ≤ 1 km, radii ≥ 0,
N ≥ 1), read-only afterwards.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import InvalidInput
from ..control.force_direction import MAX_PERSON_COORDINATE


@dataclass(frozen=True, eq=False)
class BodyPoints:
    """A person as spheres: centres (N, 3) [m] in ``arm_base_link``, radii (N,) [m],
    regions (N names of ``config/body_model.yaml`` regions)."""

    points: np.ndarray
    radii: np.ndarray
    regions: tuple

    def __post_init__(self):
        try:
            points = np.array(self.points, dtype=float).reshape(-1, 3)
            radii = np.array(self.radii, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise InvalidInput(f"body points must be N×3 numbers and N radii, got {self.points!r}, "
                               f"{self.radii!r}") from None
        regions = (self.regions,) if isinstance(self.regions, str) else tuple(self.regions)
        n = points.shape[0]
        if n == 0:
            raise InvalidInput("body points: at least one point is needed")
        if radii.shape != (n,) or len(regions) != n:
            raise InvalidInput(f"body points: {n} points need {n} radii and {n} regions, got "
                               f"{radii.size} and {len(regions)}")
        if not np.isfinite(points).all() or np.any(np.abs(points) > MAX_PERSON_COORDINATE):
            raise InvalidInput(f"body points must be finite (and within {MAX_PERSON_COORDINATE:g} m "
                               f"of the base), got {points.tolist()}")
        if not np.isfinite(radii).all() or np.any(radii < 0):
            raise InvalidInput(f"body point radii must be finite numbers >= 0 m, got {radii.tolist()}")
        if not all(isinstance(r, str) for r in regions):
            raise InvalidInput(f"body point regions must be names, got {list(regions)!r}")
        points.flags.writeable = False
        radii.flags.writeable = False
        object.__setattr__(self, "points", points)
        object.__setattr__(self, "radii", radii)
        object.__setattr__(self, "regions", regions)

    @classmethod
    def single(cls, point, radius: float, region: str) -> "BodyPoints":
        """One body point (a ``/human/position`` PointStamped) of ``radius`` [m] and ``region``."""
        return cls(np.asarray(point, dtype=float).reshape(1, -1), [radius], (region,))

    def __len__(self) -> int:
        return self.points.shape[0]

    def same_as(self, other: "BodyPoints | None") -> bool:
        """True when ``other`` holds the same spheres and regions (no geometry update needed)."""
        return other is not None and (other is self or (
            self.regions == other.regions and np.array_equal(self.points, other.points)
            and np.array_equal(self.radii, other.radii)))
