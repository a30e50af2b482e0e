"""core.speed_profile: segments hold / ramp / brake, exact distance, text form, refusals."""
import numpy as np
import pytest

from nlg_sim_pkg.core.runway import SpeedRamp
from nlg_sim_pkg.core.speed_profile import Brake, Hold, Ramp, SpeedProfile


def test_a_hold_and_a_ramp_equal_speed_ramp():
    profile = SpeedProfile(5.0, (Hold(1.0), Ramp(30.0, 2.0)))
    ramp = SpeedRamp(start_speed=5.0, end_speed=30.0, rate=2.0, hold_before=1.0)
    t = np.linspace(0.0, 20.0, 2001)
    np.testing.assert_allclose(profile.speed(t), ramp.speed(t), rtol=0, atol=1e-12)
    np.testing.assert_allclose(profile.distance(t), ramp.distance(t), rtol=1e-14, atol=1e-12)
    np.testing.assert_array_equal(profile.acceleration(t), ramp.acceleration(t))


def test_the_distance_is_the_integral_of_the_speed_and_a_brake_stops():
    profile = SpeedProfile(10.0, (Hold(0.5), Ramp(20.0, 4.0), Hold(1.0), Brake(5.0), Hold(1.0)))
    assert profile.duration() == pytest.approx(0.5 + 2.5 + 1.0 + 4.0 + 1.0)
    assert profile.end_speed == 0.0
    t = np.linspace(0.0, 12.0, 120001)
    v = profile.speed(t)
    assert v.min() >= 0 and v[-1] == 0.0
    trapezoid = np.concatenate(([0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))))
    np.testing.assert_allclose(profile.distance(t), trapezoid, atol=1e-6)
    # the acceleration is the segment's: -5 while braking
    assert profile.acceleration(6.0) == -5.0 and profile.acceleration(3.5) == 0.0


def test_values_do_not_depend_on_the_array_they_are_evaluated_in():
    profile = SpeedProfile(3.0, (Ramp(40.0, 1.7), Brake(2.3, 1.0)))
    t = np.arange(40000) * 1e-3
    whole = profile.distance(t)
    pieces = np.concatenate([profile.distance(t[i:i + 32]) for i in range(0, t.size, 32)])
    assert whole.tobytes() == pieces.tobytes()


def test_text_round_trip():
    profile = SpeedProfile(2.0, (Hold(1.5), Ramp(30.0, 2.0), Brake(3.0, 5.0)))
    assert SpeedProfile.from_text(2.0, profile.to_text()) == profile
    assert SpeedProfile.from_text(0.0, "hold 1; ramp 10 2; brake 3").segments == (Hold(1.0), Ramp(10.0, 2.0),
                                                                              Brake(3.0))


@pytest.mark.parametrize("start, text, words", [
    (0.0, "hold -1", "duration = -1.0 s"),
    (0.0, "ramp 10 0", "rate = 0.0 m/s^2"),
    (0.0, "ramp 200 2", "speed = 200.0 m/s"),
    (5.0, "brake 2 8", "a brake ends below"),
    (0.0, "coast 3", "kind must be one of"),
    (0.0, "ramp 3", "ramp takes 2 number"),
    (0.0, "hold x", "is not a number"),
])
def test_bad_segments_are_refused_in_one_line(start, text, words):
    with pytest.raises(ValueError) as info:
        SpeedProfile.from_text(start, text)
    assert words in str(info.value) and "\n" not in str(info.value)
