"""Body model (core/safety/body_model.py): the file against the table of docs/contact-safety.md
(written from the standard's source, not from the file), the ISO/TS 15066 A.3.2 formulas against
its worked examples and their own identities, and every bad file."""

import math
from pathlib import Path

import pytest
import yaml

from lwa4_posture_control.core.safety.body_model import (contact_energy, load_body_model,
                                                         parse_body_model, permissible_speed,
                                                         predicted_force, reduced_mass)
from lwa4_posture_control.errors import InvalidInput
from lwa4_posture_control.resources import config_path

DOC = Path(__file__).resolve().parents[3] / "docs" / "contact-safety.md"


def _doc_table():
    """{region: (F_s, k [N/mm], m_H)} parsed from the table of docs/contact-safety.md."""
    rows = {}
    for line in DOC.read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 4 and cells[0] and cells[0][0].islower() and cells[1].replace(".", "").isdigit():
            rows[cells[0]] = tuple(float(c) for c in cells[1:])
    assert len(rows) == 12, rows
    return rows


@pytest.fixture(scope="module")
def body():
    return load_body_model()


def test_the_file_holds_the_docs_twelve_regions_in_order(body):
    table = _doc_table()
    assert body.names == tuple(table)
    for name, (max_force, stiffness_n_per_mm, mass) in table.items():
        region = body.region(name)
        assert region.max_force == max_force and region.mass == mass, name
        assert region.stiffness == pytest.approx(stiffness_n_per_mm * 1000.0, rel=1e-15), name   # N/m
        expected_ct = 1.0 if name in ("skull_forehead", "face") else 2.0
        assert region.transient_factor == expected_ct and region.force_limit == expected_ct * max_force
    assert "ISO/TS 15066" in body.source and "2311.13814" in body.source


# The worked examples. The face example was once given as μ = 1.375 kg (m_R = 2 kg) and
# v_max = 0.196 m/s, but 65 N/√(1.375 kg · 75 000 N/m) = 0.2024 m/s; 0.196 m/s is the value for
# m_R = 2.2 kg (μ = 1.467 kg). Both are checked: the stated μ with the formula's 0.2024, and
# 0.196 at the m_R it belongs to.
@pytest.mark.parametrize("name, m_R, mu, v_max", [("hands_fingers", 2.0, 0.4615, 1.505),
                                                  ("face", 2.0, 1.375, 0.2024),
                                                  ("face", 2.2, 1.4667, 0.196)])
def test_the_worked_examples(body, name, m_R, mu, v_max):
    region = body.region(name)
    assert reduced_mass(m_R, region.mass) == pytest.approx(mu, abs=5e-5)
    assert permissible_speed(region, m_R) == pytest.approx(v_max, abs=5e-4)


def test_force_and_energy_identities(body):
    region = body.region("lower_arms_wrists")
    for m_R in (0.3, 2.0, 17.0, math.inf):
        mu = reduced_mass(m_R, region.mass)
        assert mu == pytest.approx(1.0 / (1.0 / region.mass + (0.0 if math.isinf(m_R) else 1.0 / m_R)))
        v_max = permissible_speed(region, m_R)
        # at v_max the predicted peak force is the limit F_T, and F grows linearly with v_c
        assert predicted_force(region, m_R, v_max) == pytest.approx(region.force_limit, rel=1e-12)
        assert predicted_force(region, m_R, 0.5 * v_max) == pytest.approx(0.5 * region.force_limit)
        # energy: E = ½μv² = F²/(2k) (spring model)
        v = 0.3
        assert contact_energy(region, m_R, v) == pytest.approx(0.5 * mu * v * v)
        assert contact_energy(region, m_R, v) == pytest.approx(
            predicted_force(region, m_R, v) ** 2 / (2.0 * region.stiffness))
    assert predicted_force(region, 2.0, 0.0) == 0.0 and predicted_force(region, 2.0, -0.2) == 0.0
    assert contact_energy(region, 2.0, -0.2) == 0.0
    with pytest.raises(InvalidInput):
        reduced_mass(0.0, 1.0)


def test_region_lookup_names_the_accepted_regions(body):
    assert body.index("face") == 1 and body.region("face").name == "face"
    with pytest.raises(InvalidInput, match="unknown body region 'nose'; accepted: skull_forehead"):
        body.index("nose")


def _doc():
    return yaml.safe_load(config_path("body_model.yaml").read_text())


def _write(tmp_path, doc):
    path = tmp_path / "body.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def _break(doc, index, key, value=None, delete=False):
    entry = doc["regions"][index]
    if delete:
        del entry[key]
    else:
        entry[key] = value
    return doc


@pytest.mark.parametrize("change, message", [
    (lambda d: _break(d, 3, "stiffness", delete=True), r"region 'back_shoulders': missing field 'stiffness'"),
    (lambda d: _break(d, 0, "mass", 0), r"region 'skull_forehead': field 'mass' must be a finite number > 0"),
    (lambda d: _break(d, 1, "max_force", -65), r"region 'face': field 'max_force' must be a finite number > 0"),
    (lambda d: _break(d, 2, "transient_factor", "two"), r"region 'neck': field 'transient_factor' must be a number"),
    (lambda d: _break(d, 2, "transient_factor", True), r"region 'neck': field 'transient_factor' must be a number"),
    (lambda d: _break(d, 4, "mass", float("nan")), r"region 'chest': field 'mass' must be a finite number > 0"),
    (lambda d: _break(d, 5, "colour", "red"), r"region 'abdomen': unknown field\(s\) \['colour'\]"),
    (lambda d: _break(d, 6, "name", delete=True), r"region #6: missing or empty field 'name'"),
    (lambda d: _break(d, 7, "name", "face"), r"region 'face': duplicate name"),
    (lambda d: {**d, "limits": 1}, r"unknown key\(s\) \['limits'\]"),
    (lambda d: {**d, "regions": []}, r"'regions' must be a non-empty list"),
    (lambda d: [1, 2], r"expected a mapping"),
])
def test_bad_files_give_one_line_naming_region_and_field(tmp_path, change, message):
    path = _write(tmp_path, change(_doc()))
    with pytest.raises(InvalidInput, match=message) as info:
        load_body_model(path)
    assert "\n" not in str(info.value) and str(path) in str(info.value)


def test_unreadable_and_malformed_files(tmp_path):
    with pytest.raises(InvalidInput, match="cannot read it"):
        load_body_model(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("regions: [ {name: face, \n")
    with pytest.raises(InvalidInput, match="not valid YAML") as info:
        load_body_model(bad)
    assert "\n" not in str(info.value)


def test_a_users_own_file_replaces_the_table(tmp_path):
    doc = {"source": "site risk assessment", "regions": [
        {"name": "hand", "max_force": 100, "transient_factor": 1.5, "stiffness": 50, "mass": 0.5}]}
    body = load_body_model(_write(tmp_path, doc))
    assert body.names == ("hand",) and body.region("hand").force_limit == 150.0
    assert body.region("hand").stiffness == 50_000.0
    assert parse_body_model(doc).names == ("hand",)
