"""σ*(q) by brute force, for the benchmark-suite tests (imported by test_oracle and
test_robots)."""

import numpy as np

from lwa4_posture_control.core.safety.body_model import load_body_model, permissible_speed

H = 1e-6                 # rad·s of the central difference along J⁺x′


def brute_scaling(oracle, q, tau):
    """(σ*, region of the limiting pair or None): min(1, min_i 0.8·v_max,i/a_i, σ_q) over the pairs
    within pfl_distance (σ_q: the joint speed limits' σ at q̇; region None where it binds), a_i = −ḋ_i along numpy's pinv(J)x′ by a central difference of coal's
    distance; v_max from the body model at the monitor's m_R."""
    model, monitor, config = oracle.model, oracle.monitor, oracle.config
    person = oracle.scenario.person_at(tau)
    body_model = load_body_model()
    _, x_prime, _ = oracle.trajectory.sample(tau)
    state = model.state(q, np.zeros(model.n))
    qd = np.linalg.pinv(state.J) @ x_prime

    def distances(q_eval):
        s = model.state(q_eval, np.zeros(model.n))
        monitor.evaluate(s, person)
        return {(link, body): monitor.pair_contact(s, link, body).distance
                for link in range(len(monitor.link_names)) for body in range(len(person))}

    plus, minus = distances(q + H * qd), distances(q - H * qd)
    monitor.evaluate(state, person)
    sigma, region = 1.0, None
    for (link, body), d_plus in plus.items():
        contact = monitor.pair_contact(state, link, body)
        if contact.distance > config.pfl_distance:
            continue
        a = -(d_plus - minus[(link, body)]) / (2 * H)
        if a > 1e-9:
            v_max = permissible_speed(body_model.region(contact.region), contact.reflected_mass)
            if config.safety_factor * v_max / a < sigma:
                sigma, region = config.safety_factor * v_max / a, contact.region
    # the joint speeds: σ·|q̇_j| ≤ f·q̇_max,j (the governor's σ_q)
    bounds = config.limits.speed_limit_fraction * model.limits.velocity
    joints = min(1.0, float(np.min(bounds / np.maximum(np.abs(qd), 1e-300))))
    if joints < sigma:
        sigma, region = joints, None
    return sigma, region
