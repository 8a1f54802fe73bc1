"""Live force direction u: the documented rules for good and bad human positions."""

import numpy as np
import pytest

from lwa4_posture_control.core.control.force_direction import DEFAULT, HUMAN, ForceDirection
from lwa4_posture_control.errors import InvalidInput

TIP = np.array([-0.5, 0.0, 0.7])


def _run(fd, t0, t1, dt=1e-3):
    for t in np.arange(t0, t1, dt):
        u, u_rate = fd.update(TIP, t)
    return u, u_rate


def test_follows_the_human_with_bounded_rate():
    fd = ForceDirection(time_constant=0.1)
    human = TIP + np.array([0.0, 1.0, 0.0])
    assert fd.offer_human(human, 0.0, TIP).accepted
    fd.update(TIP, 0.0)
    rates = []
    for t in np.arange(1e-3, 1.0, 1e-3):
        fd.offer_human(human, t, TIP)
        u, u_rate = fd.update(TIP, t)
        rates.append(np.linalg.norm(u_rate))
        assert np.isclose(np.linalg.norm(u), 1.0)
    assert fd.source == HUMAN
    assert np.allclose(u, [0, 1, 0], atol=0.01)
    assert max(rates) <= 2.0 / 0.1 + 1e-9


def test_rate_is_the_derivative_of_u():
    fd = ForceDirection(time_constant=0.2)
    fd.offer_human(TIP + [0.3, 0.4, 0.0], 0.0, TIP)
    fd.update(TIP, 0.0)
    _run(fd, 1e-4, 0.05, 1e-4)
    u0, rate, t_last = fd.u.copy(), fd.u_rate.copy(), fd._time
    fd.update(TIP, t_last + 1e-5)
    assert np.allclose((fd.u - u0) / 1e-5, rate, rtol=1e-3, atol=1e-4)


@pytest.mark.parametrize("bad, reason", [([np.nan, 0, 0], "finite"), ([np.inf, 0, 0], "finite"),
                                         (TIP + [0.01, 0, 0], "closer")])
def test_bad_human_positions_are_ignored_and_last_direction_kept(bad, reason):
    fd = ForceDirection(time_constant=0.0, min_distance=0.05)
    fd.offer_human(TIP + [0, 0, 1.0], 0.0, TIP)
    u_before, _ = fd.update(TIP, 0.0)
    check = fd.offer_human(bad, 0.01, TIP)
    assert not check.accepted and reason in check.reason
    u_after, _ = fd.update(TIP, 0.01)
    assert np.allclose(u_before, [0, 0, 1]) and np.allclose(u_after, u_before)
    assert sum(fd.rejected.values()) == 1


def test_silent_human_falls_back_to_default_direction():
    fd = ForceDirection(default_direction=[0, 0, -2.0], human_timeout=0.5, time_constant=0.0)
    assert fd.update(TIP, 0.0)[0].tolist() == [0, 0, -1.0] and fd.source == DEFAULT
    fd.offer_human(TIP + [0, 1.0, 0], 0.0, TIP)
    assert np.allclose(fd.update(TIP, 0.4)[0], [0, 1, 0]) and fd.source == HUMAN
    assert np.allclose(fd.update(TIP, 0.6)[0], [0, 0, -1]) and fd.source == DEFAULT


def test_bad_settings():
    with pytest.raises(InvalidInput):
        ForceDirection(default_direction=[0, 0, 0])
    with pytest.raises(InvalidInput):
        ForceDirection(human_timeout=0.0)
    with pytest.raises(InvalidInput):
        ForceDirection(time_constant=-1.0)
