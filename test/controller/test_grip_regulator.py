"""The grip regulator: eq. 1 and Table 1 of the grip-control paper, the fixed grasp as the
floor, the comfort bound as the ceiling."""
import warnings

import numpy as np
import pytest

from grip_controller.regulator import (
    CLOSE_1,
    CLOSE_2,
    HOLD,
    OPEN_1,
    OPEN_2,
    ComfortBound,
    GripRegulator,
    GripTable,
    RegulatorError,
    closing_share,
    ratio,
    table_action,
)

TABLE = GripTable()
COMFORT = ComfortBound(max_finger_force=10.0, max_grip_pwm=0.46)
FLOOR = 0.28
LIMIT = 10.0 / 1.10      # the estimated grip force held to: the bound less the 10 % margin


def test_table_1_bands_and_eq_1():
    r = [0.0, 0.9499, 0.95, 1.2499, 1.25, 1.45, 1.4501, np.inf]
    assert table_action(r, TABLE).tolist() == [CLOSE_2, CLOSE_2, CLOSE_1, CLOSE_1, HOLD, HOLD, OPEN_2, OPEN_2]
    np.testing.assert_allclose(ratio([4.0, 4.0, 0.0, -1.0], [1.0, 0.0, 1.0, 1.0], 0.5), [2.0, np.inf, 0.0, 0.0])


def regulator():
    return GripRegulator(4, TABLE, COMFORT, FLOOR)


def test_the_finger_that_needs_most_moves_the_whole_grip():
    """Finger 2 at R = 0.5 x 2 / 1.2 = 0.83 (no grip): every finger closes, though the
    others are tight, at once to what the cone asks with its safety factor (normal force in
    proportion to the command): FLOOR x 1.2 / 0.83. Stable holds, loose closes a step."""
    reg = regulator()
    normal, squeeze = np.full(4, 2.0), np.full(4, 5.0)
    u = reg.update(normal, [0.0, 1.2, 0.0, 0.0], squeeze)
    asked = FLOOR * TABLE.safety_factor / (0.5 * 2.0 / 1.2)
    np.testing.assert_allclose(u, asked)
    assert reg.actions.tolist() == [CLOSE_2] * 4
    u = reg.update(normal, [0.0, 0.75, 0.0, 0.0], squeeze)       # R = 1.33: stable
    np.testing.assert_allclose(u, asked)
    u = reg.update(normal, [0.0, 0.7, 0.0, 0.0], squeeze)        # R = 1.43: still stable
    np.testing.assert_allclose(u, asked)
    u = reg.update(normal, [0.0, 0.8, 0.0, 0.0], squeeze)        # R = 1.25: stable edge
    np.testing.assert_allclose(u, asked)
    u = reg.update(normal, [0.0, 0.9, 0.0, 0.0], squeeze)        # R = 1.11: loose, one step
    np.testing.assert_allclose(u, asked + TABLE.step)


def test_a_closing_step_goes_to_each_finger_in_proportion_to_its_squeeze():
    """The fingers the limb is pushed into close most: a loose grip (R = 1.11, one step) with
    the squeeze 8, 8, 4, 2 N closes 1, 1, 1/2, 1/4 of the step; opening is not shared out; a
    finger off the limb does not close, and with no squeeze at all every finger does."""
    np.testing.assert_allclose(closing_share([8.0, 8.0, 4.0, 2.0]), [1.0, 1.0, 0.5, 0.25])
    np.testing.assert_allclose(closing_share([0.0, 0.0, 0.0, 0.0]), [1.0] * 4)
    np.testing.assert_allclose(closing_share([3.0, -1.0, 3.0, 0.0]), [1.0, 0.0, 1.0, 0.0])
    np.testing.assert_allclose(closing_share([0.5, 0.25, 0.5, 0.5]), [1.0, 0.5, 1.0, 1.0])   # under 1 N too
    reg = regulator()
    u = reg.update(np.full(4, 2.0), np.full(4, 0.9), [8.0, 8.0, 4.0, 2.0])
    np.testing.assert_allclose(u, FLOOR + TABLE.step * np.array([1.0, 1.0, 0.5, 0.25]))
    reg.command[:] = 0.40
    u = reg.update(np.full(4, 2.0), np.zeros(4), [8.0, 8.0, 4.0, 2.0])    # tight: open 2 steps
    np.testing.assert_allclose(u, 0.40 - 2 * TABLE.step)


def test_closing_to_the_cone_stops_where_the_squeeze_would_reach_the_bound():
    """R = 0.5 asks for 0.30 x 1.2 / 0.5 = 0.72; a squeeze of 8 N grown in the same
    proportion reaches the 10 N bound less the estimate's 10 % margin at 0.30 x 9.09 / 8 =
    0.341: the grip goes there."""
    assert TABLE.force_limit(COMFORT) == pytest.approx(LIMIT)
    reg = regulator()
    reg.command[:] = 0.30
    u = reg.update(np.full(4, 2.0), np.full(4, 2.0), np.full(4, 8.0))
    np.testing.assert_allclose(u, 0.30 * LIMIT / 8.0)
    reg = regulator()                  # a loose grip's one step, too, stops at the limit
    reg.command[:] = 0.40
    squeeze = LIMIT - 0.05
    u = reg.update(np.full(4, 2.0), np.full(4, 0.9), np.full(4, squeeze))      # R = 1.11: loose
    np.testing.assert_allclose(u, 0.40 * LIMIT / squeeze)
    assert u[0] - 0.40 < TABLE.step
    reg = GripRegulator(4, GripTable(force_margin=0.0), COMFORT, FLOOR)     # no margin: to 10 N
    reg.command[:] = 0.30
    u = reg.update(np.full(4, 2.0), np.full(4, 2.0), np.full(4, 8.0))
    np.testing.assert_allclose(u, 0.30 * COMFORT.max_finger_force / 8.0)


def test_the_grip_is_given_back_only_when_the_fixed_grasp_would_hold_the_load():
    """Tight at the present grip is not enough to open: R x FLOOR / command must still be
    tight (the load T no longer shows a static shear once a slip stops); with the load gone
    the grip opens 2 steps a time, back to the fixed grasp and no lower."""
    reg = regulator()
    reg.command[:] = 0.42
    normal, squeeze = np.full(4, 2.0), np.full(4, 5.0)
    u = reg.update(normal, np.full(4, 0.5), squeeze)             # R = 2.0, but 2.0 x 0.28 / 0.42 = 1.33
    np.testing.assert_allclose(u, 0.42)
    assert reg.actions.tolist() == [HOLD] * 4
    u = reg.update(normal, np.full(4, 0.4), squeeze)             # R = 2.5: 1.67 at the fixed grasp: open
    np.testing.assert_allclose(u, 0.42 - 2 * TABLE.step)
    for _ in range(20):
        u = reg.update(normal, np.zeros(4), squeeze)             # no load
    np.testing.assert_allclose(u, FLOOR)


def test_comfort_bound_caps_the_grip_and_the_limb_is_let_slide():
    """A load no grip within the bound holds: the grip closes to max_grip_pwm and stays
    there (reported beyond the bound), never above; a squeeze already at the finger-force
    limit stops closing at once; a grip squeezing past it opens back in proportion."""
    reg = regulator()
    commands = [reg.update(np.full(4, 2.0), np.full(4, 5.0), np.full(4, 5.0)) for _ in range(60)]
    assert np.max(commands) == pytest.approx(COMFORT.max_grip_pwm)
    np.testing.assert_allclose(commands[-1], COMFORT.max_grip_pwm)
    assert reg.at_bound.all() and reg.beyond_bound.all()
    # 1.2 x 5 / 0.5 = 12 N needed of the pad, which at the bound has 2 x 9.09 / 5 = 3.6 N
    reg = regulator()
    u = reg.update(np.full(4, 2.0), np.full(4, 5.0), [LIMIT, 12.0, 11.0, 10.5])
    np.testing.assert_allclose(u, FLOOR)
    assert reg.actions.tolist() == [HOLD] * 4
    reg.command[:] = 0.40          # a grip force past the limit: back in proportion to it
    u = reg.update(np.full(4, 2.0), np.full(4, 5.0), [10.2, 12.0, 11.0, 10.5])
    np.testing.assert_allclose(u, 0.40 * LIMIT / 10.2)
    assert reg.actions.tolist() == [OPEN_1] * 4
    reg.command[:] = 0.40          # ... at least a step
    u = reg.update(np.full(4, 2.0), np.full(4, 5.0), [LIMIT + 0.02, 12.0, 11.0, 10.5])
    np.testing.assert_allclose(u, 0.40 - TABLE.step)
    # a person pushing into fingers 1 and 4 (their squeeze alone above the bound) is not the
    # grip: they close to what the cone asks, the others by their 5 / 12 share of that step
    reg = regulator()
    u = reg.update(np.full(4, 2.0), [0.0, 1.2, 0.0, 0.0], [12.0, 5.0, 5.0, 12.0])
    asked = FLOOR * TABLE.safety_factor / (0.5 * 2.0 / 1.2)
    np.testing.assert_allclose(u, [asked, FLOOR + (asked - FLOOR) * 5 / 12, FLOOR + (asked - FLOOR) * 5 / 12, asked])


def test_the_grip_opens_when_the_estimated_squeeze_exceeds_the_bound_below_the_fixed_grasp_if_need_be():
    """The bound is on the force: a pull wedging the forearm into the fingers raises every
    finger's squeeze with no more command. Past the limit the grip opens in proportion to
    it, from the fixed grasp too (the limb is let slide out), whatever Table 1 asks (here
    R = 0.5 x 1 / 2 = 0.25: no grip, close); within the limit again it goes back to the
    fixed grasp and closes from there as the squeeze allows."""
    reg = regulator()
    u = reg.update(np.full(4, 1.0), np.full(4, 2.0), [12.0, 13.0, 12.5, 14.0])
    np.testing.assert_allclose(u, FLOOR * LIMIT / 12.0)
    assert (u < FLOOR).all() and reg.actions.tolist() == [OPEN_1] * 4
    u = reg.update(np.full(4, 1.0), np.full(4, 2.0), np.full(4, 30.0))
    np.testing.assert_allclose(u, FLOOR * LIMIT / 12.0 * LIMIT / 30.0)
    for _ in range(200):                        # a wedge no opening relieves: open, to zero
        u = reg.update(np.full(4, 1.0), np.full(4, 2.0), np.full(4, 30.0))
    np.testing.assert_allclose(u, 0.0)
    u = reg.update(np.full(4, 1.0), np.full(4, 2.0), np.full(4, 9.0))       # within: the floor
    np.testing.assert_allclose(u, FLOOR)
    u = reg.update(np.full(4, 1.0), np.full(4, 2.0), np.full(4, 9.0))       # then closes
    np.testing.assert_allclose(u, FLOOR * LIMIT / 9.0)


def test_a_grip_opened_to_zero_comes_back_by_the_fixed_grasp_with_no_normal_force():
    """After a wedge opened the grip to 0, an estimate with no normal force (R = 0: no
    grip) and the squeeze within the limit: the grip is the fixed grasp again, a number."""
    reg = regulator()
    reg.command[:] = 0.0
    u = reg.update(np.zeros(4), np.full(4, 2.0), np.full(4, 3.0))
    np.testing.assert_allclose(u, FLOOR)
    u = reg.update(np.zeros(4), np.full(4, 2.0), np.full(4, 3.0))       # then closes, capped
    np.testing.assert_allclose(u, min(FLOOR * LIMIT / 3.0, COMFORT.max_grip_pwm))
    u = reg.update(np.zeros(4), np.full(4, 2.0), np.zeros(4))            # no squeeze: no cap
    np.testing.assert_allclose(u, COMFORT.max_grip_pwm)


def test_the_command_is_always_a_number_within_zero_and_the_bound():
    """Estimates drawn with zeros, no load and wedges past the limit, in any order."""
    rng = np.random.default_rng(5)
    reg = regulator()
    for _ in range(2000):
        normal = rng.choice([0.0, 0.5, 3.0], 4)
        tangential = rng.choice([0.0, 0.3, 4.0], 4)
        squeeze = rng.choice([0.0, 5.0, 9.0, 30.0], 4)
        u = reg.update(normal, tangential, squeeze)
        assert np.isfinite(u).all() and (u >= 0).all() and (u <= COMFORT.max_grip_pwm).all()


def test_offline_run_is_the_same_as_one_estimate_at_a_time():
    rng = np.random.default_rng(3)
    normal, tangential, squeeze = rng.uniform(0, 4, (3, 200, 4))
    batch = regulator().run(normal, tangential, squeeze)
    reg = regulator()
    online = np.array([reg.update(n, t, s) for n, t, s in zip(normal, tangential, squeeze)])
    np.testing.assert_array_equal(batch, online)
    assert (batch >= FLOOR).all() and (batch <= COMFORT.max_grip_pwm).all()


@pytest.mark.parametrize('kwargs, match', [
    (dict(mu=0.0), 'mu'), (dict(safety_factor=0.9), 'safety_factor'),
    (dict(loose=1.3), 'bands'), (dict(step=0.0), 'step'), (dict(force_margin=-0.01), 'force_margin'),
    (dict(force_margin=0.51), 'force_margin'), (dict(mu=2.01), 'mu'), (dict(step=0.11), 'step')])
def test_bad_parameters_are_refused(kwargs, match):
    with pytest.raises(RegulatorError, match=match):
        GripTable(**kwargs)


def test_floor_above_the_comfort_bound_is_refused():
    with pytest.raises(RegulatorError, match='floor'):
        GripRegulator(4, TABLE, COMFORT, 0.5)


def test_the_parameter_ranges_are_inclusive_where_they_say_so():
    GripTable(safety_factor=1.0)
    GripTable(safety_factor=3.0)                      # [1, 3]
    GripTable(mu=2.0, step=0.1)                       # (0, 2], (0, 0.1]
    GripTable(force_margin=0.0)
    GripTable(force_margin=0.5)                       # [0, 0.5]
    with pytest.raises(RegulatorError, match='bands'):
        GripTable(stable=1.45, tight=1.45)            # loose < stable < tight, strictly
    with pytest.raises(RegulatorError, match='bands'):
        GripTable(loose=0.0)
    GripRegulator(4, TABLE, COMFORT, 0.0)             # floor in [0, max_grip_pwm]
    GripRegulator(4, TABLE, COMFORT, COMFORT.max_grip_pwm)
    with pytest.raises(RegulatorError, match='floor -0.01'):
        GripRegulator(4, TABLE, COMFORT, -0.01)


def test_before_any_estimate_no_finger_is_at_or_beyond_the_bound_and_reset_restores_the_grasp():
    reg = regulator()
    assert reg.beyond_bound.tolist() == [False] * 4 and reg.at_bound.tolist() == [False] * 4
    assert reg.actions.tolist() == [HOLD] * 4 and reg.command.tolist() == [FLOOR] * 4
    for _ in range(60):                               # closed to the bound under a load
        reg.update(np.full(4, 2.0), np.full(4, 5.0), np.full(4, 5.0))
    assert reg.at_bound.all() and reg.actions.tolist() == [HOLD] * 4
    reg.update(np.full(4, 2.0), np.full(4, 1.2), np.full(4, 5.0))   # R = 0.83: closing, at the bound
    reg.reset()
    assert reg.command.tolist() == [FLOOR] * 4 and reg.actions.tolist() == [HOLD] * 4
    assert not reg.at_bound.any()


def test_a_loose_grip_at_the_squeeze_bound_holds_one_step_as_two():
    # R = 0.5 x 2 / 0.9 = 1.11 (loose: close one step) with the squeeze at the finger-force
    # bound: it holds, as it does for two steps.
    for tangential, action in ((0.9, CLOSE_1), (1.2, CLOSE_2)):
        assert table_action(ratio(2.0, tangential, TABLE.mu), TABLE) == action
        reg = regulator()
        u = reg.update(np.full(4, 2.0), np.full(4, tangential), np.full(4, LIMIT))
        np.testing.assert_allclose(u, FLOOR)
        assert reg.actions.tolist() == [HOLD] * 4 and reg.at_bound.all()


def test_eq_1_with_no_load_or_no_normal_force_is_quiet():
    """No load (0 / 0 among them) is no numerical event: no RuntimeWarning per sample, in
    eq. 1 nor in the regulator's step (a finger off the limb: no normal force, no squeeze)."""
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        r = ratio([0.0, 2.0, 0.0, 0.0], [0.0, 0.0, 1.0, -1.0], TABLE.mu)
        regulator().update(np.array([2.0, 2.0, 2.0, 0.0]), np.full(4, 0.5), np.array([5.0, 5.0, 5.0, 0.0]))
    assert r.tolist() == [np.inf, np.inf, 0.0, np.inf]


def test_a_loaded_finger_with_no_squeeze_is_beyond_the_bound():
    """A pad that does not squeeze has no normal force to scale up to the bound: any load
    on it, however small (0.1 N asks 0.24 N at the safety factor), is beyond what it gives."""
    reg = regulator()
    squeeze = np.array([5.0, 5.0, 5.0, 0.0])
    reg.update(np.full(4, 2.0), np.full(4, 0.1), squeeze)
    assert reg.beyond_bound.tolist() == [False, False, False, True]
