"""The scenario files of the suite (pfl_bench/scenario.py): the packaged suite loads, a bad
file is refused with one line naming the problem, and the person's motion follows o(τ)."""

import numpy as np
import pytest
import yaml

from lwa4_posture_control.errors import InvalidInput
from lwa4_posture_control.pfl_bench.scenario import BenchScenario, load_scenario, load_suite

GOOD = {"description": "d", "duration": 3.0,
        "params": {"trajectory": {"type": "waypoints", "waypoints": [-0.5, -0.1, 0.73],
                                  "waypoint_times": [1.0]}},
        "person": {"points": [{"name": "f", "region": "face", "radius": 0.08,
                               "position": [-0.5, -0.3, 0.73]}],
                   "motion": {"direction": [0, 2, 0], "amplitude": 0.2, "start": 0.5,
                              "duration": 2.0}}}


def _write(tmp_path, doc, name="s.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(doc))
    return path


def test_packaged_suite():
    scenarios = load_suite()
    assert len(scenarios) >= 4
    for scenario in scenarios:
        assert "face" in scenario.regions          # the region that binds on this arm
        config = scenario.controller_config("none")
        assert config.speed_governor == "iso_ts_15066" and config.objective_point == "contact"
        assert scenario.controller_config("none", governed=False).speed_governor == "off"
        assert BenchScenario.from_dict(scenario.as_dict()) == scenario


def test_motion_follows_path_time(tmp_path):
    scenario = load_scenario(_write(tmp_path, GOOD))
    start = scenario.person_at(0.0).points[0]
    np.testing.assert_allclose(start, (-0.5, -0.5, 0.73))                    # −A before τ_0
    np.testing.assert_allclose(scenario.person_at(1.5).points[0], (-0.5, -0.1, 0.73))  # +A mid-walk
    np.testing.assert_allclose(scenario.person_at(9.0).points[0], start)     # back after it


@pytest.mark.parametrize("change, message", [
    (lambda d: d["person"]["points"][0].update(region="nose"), "unknown body region 'nose'"),
    (lambda d: d.pop("duration"), "duration: expected a finite number"),
    (lambda d: d["person"]["motion"].update(direction=[0, 0, 0]), "direction: must be non-zero"),
    (lambda d: d.update(extra=1), "unknown key extra"),
    (lambda d: d["params"].update(kp=-1.0), "params: parameter kp"),
    (lambda d: d["person"].update(points=[]), "person.points: expected a non-empty list"),
])
def test_bad_file_one_line(tmp_path, change, message):
    doc = yaml.safe_load(yaml.safe_dump(GOOD))
    change(doc)
    with pytest.raises(InvalidInput, match=message) as info:
        load_scenario(_write(tmp_path, doc))
    assert "\n" not in str(info.value)
