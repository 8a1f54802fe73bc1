"""A small validation run (validation/): a few simulated collisions of the free arm and of
the arm under its posture controller against the predictions, with the step halving."""

import numpy as np
import pytest

from lwa4_posture_control.core.offline.experiment import PAPER_Q0
from lwa4_posture_control.core.robot.model import ArmModel
from lwa4_posture_control.core.safety.body_model import load_body_model
from lwa4_posture_control.core.safety.contact import ContactMonitor
from lwa4_posture_control.validation.campaign import case_row, summary_lines
from lwa4_posture_control.validation.cases import CONTROLLER_PARAMETERS, Posture, make_case

PERSON = (-0.55, 0.25, 0.55)


@pytest.fixture(scope="module")
def setting():
    arm = ArmModel()
    body_model = load_body_model()
    q = np.array(PAPER_Q0)
    state = arm.state(q, np.zeros(arm.n))
    qd = np.linalg.pinv(state.J) @ np.array([-0.1, 0.05, 0.0])   # the tip toward the person
    return arm, body_model, ContactMonitor(arm, body_model), Posture(q, qd, "test", PERSON, 0.15, 0.0)


def _row(setting, link, region, controller, oblique=0.0, speed=0.25):
    arm, body_model, monitor, posture = setting
    index = monitor.link_names.index(link)
    case = make_case(arm, monitor, body_model, posture, index, region, oblique, speed, controller,
                     CONTROLLER_PARAMETERS)
    row = case_row(case)
    assert row["status"] == "ok", row["error"]
    return row


@pytest.mark.parametrize("link, region", [("arm_7_link", "hands_fingers"), ("arm_6_link", "face"),
                                          ("arm_5_link", "chest")])
def test_free_arm_head_on_peak_is_the_iso_prediction(setting, link, region):
    row = _row(setting, link, region, "off")
    assert row["approach_speed"] > 0.04
    assert row["reflected_mass_mujoco"] == pytest.approx(row["reflected_mass"], rel=1e-9)
    assert row["predicted_force_controlled"] == row["predicted_force"]
    assert abs(row["ratio"] - 1.0) <= 0.01, row
    assert abs(row["ratio_motion"] - 1.0) <= 0.01, row       # with the motion during the contact
    assert row["first_peak_force"] == pytest.approx(row["simulated_peak_force"], rel=1e-9)  # one peak
    assert row["halvings"] <= 3 and row["physics_step"] <= 1e-4   # converged to 0.1 %


def test_controller_pushes_on_and_the_correction_follows(setting):
    """Chest (soft, long contact) under the 1 kHz controller: the ISO formula is too low, the
    controller-aware prediction is within 2 %."""
    row = _row(setting, "arm_6_link", "chest", "on")
    assert row["ratio_iso"] > 1.03, row
    assert row["predicted_force_controlled"] > row["predicted_force"]
    # the monitor's prediction (with the motion terms) is never below the frozen-posture κ
    assert row["predicted_force_controlled"] >= row["predicted_force_frozen"] * (1 - 1e-9)
    assert abs(row["ratio_frozen"] - 1.0) <= 0.02, row
    assert abs(row["ratio"] - 1.0) <= 0.02, row
    assert abs(row["ratio_motion"] - 1.0) <= 0.02, row
    hand = _row(setting, "arm_7_link", "hands_fingers", "on")   # short contact: little effect
    assert abs(hand["ratio"] - 1.0) <= 0.02 and hand["ratio_iso"] < 1.02, hand
    lines = summary_lines([row, hand])
    assert len(lines) == 1 and lines[0].startswith("controller on, head-on: 2 collisions")
