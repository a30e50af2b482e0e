"""The inputs gear_dynamics holds (nodes/gear/input_latches.py): validation, hold, time-outs, on a fake clock."""

import math
from types import SimpleNamespace

import pytest
from fake_clock import FakeClock

from nlg_sim_pkg.nodes.gear.input_latches import (
    ExcitationLatch,
    TorqueLatch,
    excitation_refusal,
    torque_refusal,
    torque_stamp_refusal,
)


def excitation(distance=10.0, speed=10.0, **fields):
    values = dict(speed=speed, acceleration=0.0, distance=distance, roll_moment=1.0, vertical_force=2.0)
    return SimpleNamespace(**{**values, **fields})


@pytest.mark.parametrize('field', ['speed', 'acceleration', 'distance', 'roll_moment', 'vertical_force'])
@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf])
def test_a_non_finite_excitation_field_is_refused(field, bad):
    assert excitation_refusal(excitation(**{field: bad})) is not None
    assert excitation_refusal(excitation()) is None


def test_a_negative_speed_is_refused_and_the_reason_names_units():
    why = excitation_refusal(excitation(speed=-1.0))
    assert why is not None and 'm/s' in why and 'N m' in why


def test_torque_values_and_stamps():
    assert torque_refusal(100.0, 5000.0) is None
    assert 'N m' in torque_refusal(5001.0, 5000.0) and torque_refusal(math.nan, 5000.0)
    now = 50 * 10**9
    assert torque_stamp_refusal(now - 50_000_000, now, timeout=0.1, tolerance=0.05) is None
    assert 'before now' in torque_stamp_refusal(now - 200_000_000, now, timeout=0.1, tolerance=0.05)
    assert torque_stamp_refusal(now - 10**10, now, timeout=0.0, tolerance=0.05) is None  # 0: never too old
    assert 'after now' in torque_stamp_refusal(now + 60_000_000, now, timeout=0.1, tolerance=0.05)


def test_a_torque_holds_until_it_is_older_than_the_timeout_then_zero_applies():
    clock = FakeClock()
    latch = TorqueLatch(clock)
    assert latch.applied(0.1) == (0.0, False)  # none yet: 0 N m, not a stale fallback
    latch.take(7.5)
    clock.advance(0.05)
    assert latch.applied(0.1) == (7.5, False)
    clock.advance(0.1)
    assert latch.applied(0.1) == (0.0, True)
    assert latch.applied(0.0) == (7.5, False)  # timeout 0: never stale
    latch.forget_arrival()
    assert latch.received is None and latch.applied(0.1) == (7.5, False)


def test_an_excitation_is_lost_after_the_timeout_once_and_back_when_one_arrives():
    clock = FakeClock()
    latch = ExcitationLatch(clock)
    latch.take(excitation())
    assert latch.update(timeout=1.0, running=True) is None and not latch.lost
    clock.advance(1.5)
    assert not latch.lost  # queries do not change it
    assert latch.update(1.0, running=False) is None  # not running: no loss
    assert latch.update(1.0, running=True) == 'lost' and latch.lost
    assert latch.update(1.0, running=True) is None  # said once
    assert latch.age() == pytest.approx(1.5)
    latch.take(excitation(distance=11.0))
    assert latch.update(1.0, running=True) == 'back' and not latch.lost
    clock.advance(100.0)
    assert latch.update(0.0, running=True) is None  # timeout 0: never lost


def test_an_excitation_behind_the_gears_distance_is_refused_but_not_one_after_a_reset_to():
    latch = ExcitationLatch(FakeClock())
    latch.take(excitation(distance=100.0))
    assert latch.distance_refusal(excitation(distance=95.0)) is None  # within 1 m + 0.5 s at 10 m/s
    why = latch.distance_refusal(excitation(distance=3.0))  # a runway restarted at 0
    assert why is not None and '100.000 m' in why
    latch.reset_distance = 1000.0  # ~/reset_to distance 1000 m: the states say so until the runway has it
    assert latch.distance() == 1000.0
    assert latch.distance_refusal(excitation(distance=3.0)) is None
    latch.take(excitation(distance=101.0))
    assert latch.distance() == 1000.0  # the runway has not taken it over yet
    latch.take(excitation(distance=1000.2))
    assert latch.reset_distance is None and latch.distance() == 1000.2
