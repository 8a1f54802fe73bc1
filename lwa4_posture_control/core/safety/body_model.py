"""Body regions and the ISO/TS 15066 transient-contact model (docs/contact-safety.md).

Public API:
    ``BodyRegion`` (name, max_force F_s [N], transient_factor c_T [1], stiffness k [N/m],
    mass m_H [kg]; ``force_limit`` = F_T = c_T·F_s [N]),
    ``BodyModel`` (``names``: tuple in file order — the index published as ``body_region``
    on /posture_controller/contact; ``region(name)``, ``index(name)``, ``source``),
    ``load_body_model(path=None)`` (None: the package's ``config/body_model.yaml``),
    ``reduced_mass``, ``permissible_speed``, ``predicted_force``, ``contact_energy``.

Two-body transient contact (ISO/TS 15066:2016 A.3.2), for a robot part of reflected mass
m_R [kg] approaching a body region at v_c [m/s]:
    μ = (1/m_H + 1/m_R)⁻¹ [kg],  F_T = c_T·F_s [N],  v_max = F_T/√(μk) [m/s],
    F = v_c√(μk) [N] (0 for v_c ≤ 0: receding),  E = ½μv_c² [J].
The standard approximates m_R by half the moving mass plus the payload; here m_R is the
posture-dependent reflected mass at the contact point (``contact.py``). Not a certified
safety function: an estimate in simulation.

The file (``config/body_model.yaml``) is validated on load like a generate_parameter_library
parameter file: every field present, typed and > 0, no unknown key, unique names; a problem is
one ``InvalidInput`` line naming the file, the region and the field. Stiffness is given in
N/mm as in the standard's table and converted to N/m here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import yaml

from ... import resources
from ...errors import InvalidInput

BODY_MODEL_FILE = "body_model.yaml"
#: the fields of one region in the file, with their units there
REGION_FIELDS = {"max_force": "N", "transient_factor": "1", "stiffness": "N/mm", "mass": "kg"}
_TOP_LEVEL = {"source", "regions"}
N_PER_MM = 1000.0   # N/m per N/mm


@dataclass(frozen=True)
class BodyRegion:
    """One body region: F_s [N], c_T [1], k [N/m] (note: N/m, the file holds N/mm), m_H [kg]."""

    name: str
    max_force: float
    transient_factor: float
    stiffness: float
    mass: float

    @property
    def force_limit(self) -> float:
        """Transient force limit F_T = c_T·F_s [N]."""
        return self.transient_factor * self.max_force


@dataclass(frozen=True)
class BodyModel:
    """The body regions of one file, in file order."""

    regions: tuple
    source: str = ""
    path: str = ""

    @cached_property
    def names(self) -> tuple:
        """Region names in file order (index = ``body_region`` on the contact topic); built
        once (the contact monitor asks for them at every person update)."""
        return tuple(region.name for region in self.regions)

    @cached_property
    def _indices(self) -> dict:
        return {name: i for i, name in enumerate(self.names)}

    def index(self, name: str) -> int:
        """Index of region ``name``; ``InvalidInput`` listing the accepted names."""
        try:
            return self._indices[name]
        except KeyError:
            raise InvalidInput(f"unknown body region {name!r}; accepted: "
                               f"{', '.join(self.names)}") from None

    def region(self, name: str) -> BodyRegion:
        """The region called ``name``; ``InvalidInput`` listing the accepted names."""
        return self.regions[self.index(name)]


def _field(where: str, entry: dict, key: str) -> float:
    if key not in entry:
        raise InvalidInput(f"{where}: missing field {key!r} [{REGION_FIELDS[key]}]")
    value = entry[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InvalidInput(f"{where}: field {key!r} must be a number [{REGION_FIELDS[key]}], "
                           f"got {value!r}")
    value = float(value)
    if not (math.isfinite(value) and value > 0.0):
        raise InvalidInput(f"{where}: field {key!r} must be a finite number > 0 "
                           f"[{REGION_FIELDS[key]}], got {value!r}")
    return value


def parse_body_model(doc, origin: str = "body model") -> BodyModel:
    """Validate a loaded YAML document (see the module docstring); ``origin`` names it in errors."""
    if not isinstance(doc, dict):
        raise InvalidInput(f"{origin}: expected a mapping with 'regions', got {type(doc).__name__}")
    unknown = set(doc) - _TOP_LEVEL
    if unknown:
        raise InvalidInput(f"{origin}: unknown key(s) {sorted(map(str, unknown))}; "
                           f"accepted: {sorted(_TOP_LEVEL)}")
    entries = doc.get("regions")
    if not isinstance(entries, list) or not entries:
        raise InvalidInput(f"{origin}: 'regions' must be a non-empty list of regions")
    regions, seen = [], set()
    for i, entry in enumerate(entries):
        if not isinstance(entry, dict):
            raise InvalidInput(f"{origin}: region #{i} must be a mapping, got {entry!r}")
        name = entry.get("name")
        if not isinstance(name, str) or not name.strip():
            raise InvalidInput(f"{origin}: region #{i}: missing or empty field 'name'")
        where = f"{origin}: region {name!r}"
        if name in seen:
            raise InvalidInput(f"{where}: duplicate name")
        seen.add(name)
        extra = set(entry) - set(REGION_FIELDS) - {"name"}
        if extra:
            raise InvalidInput(f"{where}: unknown field(s) {sorted(map(str, extra))}; "
                               f"accepted: name, {', '.join(REGION_FIELDS)}")
        regions.append(BodyRegion(name, _field(where, entry, "max_force"),
                                  _field(where, entry, "transient_factor"),
                                  _field(where, entry, "stiffness") * N_PER_MM,
                                  _field(where, entry, "mass")))
    source = doc.get("source", "")
    if not isinstance(source, str):
        raise InvalidInput(f"{origin}: 'source' must be a string, got {source!r}")
    return BodyModel(tuple(regions), source)


def load_body_model(path: str | Path | None = None) -> BodyModel:
    """The body model in ``path`` (None or "": the package's ``config/body_model.yaml``),
    validated; ``InvalidInput`` (one line naming the file, region and field) otherwise."""
    path = resources.config_path(BODY_MODEL_FILE) if path in (None, "") else Path(path)
    try:
        doc = yaml.safe_load(Path(path).read_text())
    except OSError as exc:
        raise InvalidInput(f"body model file {path}: cannot read it ({exc.strerror or exc})") from None
    except yaml.YAMLError as exc:
        first = str(exc).strip().splitlines()[0]
        raise InvalidInput(f"body model file {path}: not valid YAML ({first})") from None
    model = parse_body_model(doc, f"body model file {path}")
    return BodyModel(model.regions, model.source, str(path))


# --------------------------------------------------------------------------- A.3.2 formulas

def reduced_mass(m_R: float, m_H: float) -> float:
    """μ = (1/m_H + 1/m_R)⁻¹ [kg]; m_R = ∞ (a part that cannot move toward u_c) gives m_H."""
    if m_R <= 0.0 or m_H <= 0.0:
        raise InvalidInput(f"masses must be > 0 kg, got m_R={m_R}, m_H={m_H}")
    return 1.0 / (1.0 / m_H + 1.0 / m_R)


def permissible_speed(region: BodyRegion, m_R: float) -> float:
    """v_max = F_T/√(μk) [m/s] for reflected mass m_R [kg] against ``region``."""
    return region.force_limit / math.sqrt(reduced_mass(m_R, region.mass) * region.stiffness)


def predicted_force(region: BodyRegion, m_R: float, v_c: float) -> float:
    """Peak transient force F = v_c√(μk) [N] at approach speed v_c [m/s]; 0 for v_c ≤ 0."""
    if not v_c > 0.0:
        return 0.0
    return v_c * math.sqrt(reduced_mass(m_R, region.mass) * region.stiffness)


def contact_energy(region: BodyRegion, m_R: float, v_c: float) -> float:
    """Transferred energy E = ½μv_c² [J] at approach speed v_c [m/s]; 0 for v_c ≤ 0."""
    if not v_c > 0.0:
        return 0.0
    return 0.5 * reduced_mass(m_R, region.mass) * v_c * v_c
