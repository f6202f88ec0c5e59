"""The estimator's output filters (force_estimator.filters): what each does to a constant,
a step, a drop, a gap and a tare; offline and online the same numbers; the noises fitted
from the real recordings."""
import numpy as np
import pytest

from force_estimator.analytical import AnalyticalModel
from force_estimator.contact_forces import ContactForces
from force_estimator.estimator import AnalyticalEstimate, EstimatorError, WrenchEstimator
from force_estimator.filters import (
    KALMAN_NOISE,
    RESET_GAP,
    FilterError,
    MovingAverage,
    RandomWalkKalman,
    fit_random_walk,
    make_filter,
    output_filters,
    still_samples,
)
from gripper_model.description import load_description
from phri_tools.bagio import read_gripper_bag
from phri_tools.offline import estimate_bag
from test.support.paths import REAL_BAGS

FOUR = load_description('taislab_4f_compliant')
PERIOD_NS = 10_000_000          # 100 Hz
# A slow Kalman filter (q dt / r = 0.01), so its lag spans several samples; its
# steady-state gain solves K² / (1 - K) = q dt / r.
SLOW_Q, SLOW_R = np.array([1.0, 1.0, 1.0]), np.array([1.0, 1.0, 1.0])
A = SLOW_Q[0] * PERIOD_NS * 1e-9 / SLOW_R[0]
STEADY_GAIN = (-A + np.sqrt(A * A + 4 * A)) / 2


def stamps(n, start=10**12):
    return start + np.arange(n, dtype=np.int64) * PERIOD_NS


def online(f, values, stamps_ns, valid=None):
    out = np.full(np.shape(values), np.nan)
    for k in range(len(values)):
        if valid is None or valid[k]:
            out[k] = f.step(values[k], int(stamps_ns[k]))
    return out


FILTERS = [lambda: MovingAverage(7), lambda: RandomWalkKalman(SLOW_Q, SLOW_R),
           lambda: make_filter('kalman', noise=KALMAN_NOISE['taislab_4f_compliant']['wrench'])]


@pytest.mark.parametrize('make', FILTERS)
def test_a_constant_input_converges_to_it(make):
    f = make()
    values = np.vstack([np.zeros((1, 3)), np.tile([4.0, -2.0, 0.3], (400, 1))])
    out = f.batch(values, stamps(len(values)))
    np.testing.assert_allclose(out[-1], [4.0, -2.0, 0.3], rtol=1e-12)


def test_the_moving_average_ramps_a_step_over_its_window():
    window = 7
    values = np.vstack([np.zeros((20, 3)), np.ones((20, 3))])
    out = MovingAverage(window).batch(values, stamps(40))
    np.testing.assert_allclose(out[20:20 + window, 0], np.arange(1, window + 1) / window, rtol=1e-12)
    np.testing.assert_array_equal(out[20 + window - 1:], 1.0)


def test_the_kalman_step_response_is_the_exponential_of_its_steady_state_gain():
    """Settled at zero, a unit step reaches 1 - (1 - K)^(j + 1) j samples later: an
    exponential with the steady-state gain K, mean delay (1 - K) / K samples."""
    values = np.vstack([np.zeros((500, 3)), np.ones((30, 3))])
    out = RandomWalkKalman(SLOW_Q, SLOW_R).batch(values, stamps(len(values)))
    j = np.arange(30)
    np.testing.assert_allclose(out[500:, 0], 1 - (1 - STEADY_GAIN) ** (j + 1), rtol=1e-9)
    half = int(np.argmax(out[500:, 0] >= 0.5))
    assert half == int(np.ceil(np.log(0.5) / np.log(1 - STEADY_GAIN))) - 1


@pytest.mark.parametrize('make', FILTERS)
def test_offline_and_online_give_the_same_numbers_with_drops_gaps_and_a_clock_step(make):
    rng = np.random.default_rng(3)
    n = 600
    values = np.cumsum(rng.normal(0, 0.3, (n, 3)), axis=0) + rng.normal(0, 0.1, (n, 3))
    t = stamps(n) + rng.integers(-3_000_000, 3_000_000, n)     # jittered like the recordings
    t[300:] += int(2 * RESET_GAP * 1e9)                          # a gap that resets
    t[450:] -= int(5 * RESET_GAP * 1e9)                          # a stamp going back: a reset too
    valid = rng.random(n) > 0.1                                  # dropped samples
    expected = online(make(), values, t, valid)
    np.testing.assert_array_equal(make().batch(values, t, valid), expected)
    f = make()                                                   # a batch continues from a batch
    halves = np.vstack([f.batch(values[:200], t[:200], valid[:200]), f.batch(values[200:], t[200:], valid[200:])])
    np.testing.assert_array_equal(halves, expected)
    f = make()                                                   # and from samples one at a time
    first = online(f, values[:100], t[:100], valid[:100])
    np.testing.assert_array_equal(np.vstack([first, f.batch(values[100:], t[100:], valid[100:])]), expected)


@pytest.mark.parametrize('make', FILTERS)
def test_a_dropped_sample_is_not_fed_in_and_a_long_gap_starts_again(make):
    values = np.vstack([np.zeros((50, 3)), np.full((1, 3), 1e3), np.ones((50, 3))])
    t = stamps(len(values))
    dropped = np.ones(len(values), bool)
    dropped[50] = False
    without = np.delete(values, 50, axis=0), np.delete(t, 50)
    np.testing.assert_array_equal(np.delete(make().batch(values, t, dropped), 50, axis=0), make().batch(*without))
    # Beyond RESET_GAP the filter forgets: the first sample after it is output as it is.
    t_gap = t.copy()
    t_gap[51:] += int(RESET_GAP * 1e9) + 1
    out = make().batch(values, t_gap, dropped)
    np.testing.assert_array_equal(out[51], values[51])
    np.testing.assert_array_equal(out[51:], make().batch(values[51:], t_gap[51:]))


def test_a_tare_moves_the_filtered_output_by_the_offset_at_once():
    """The filter runs before the tare offset: the estimator tared mid-stream and a twin never
    tared differ by exactly the offset from the next sample on, no transient."""
    bag = read_gripper_bag(REAL_BAGS / 'interT1', 4)
    rows = range(740, 840)                                  # still from 750 to 800
    make = lambda: WrenchEstimator(AnalyticalEstimate(FOUR), tare_window=10,  # noqa: E731
                                   output_filter=RandomWalkKalman(SLOW_Q, SLOW_R))
    tared, plain = make(), make()
    differences = []
    for k in rows:
        a = tared.estimate_one(bag.joints[k], stamp_ns=int(bag.stamps_ns[k]))
        b = plain.estimate_one(bag.joints[k], stamp_ns=int(bag.stamps_ns[k]))
        if k == 790:
            offset = tared.tare()
        differences.append(b - a)
    np.testing.assert_array_equal(differences[:51], 0.0)
    np.testing.assert_allclose(differences[51:], np.tile(offset, (49, 1)), rtol=1e-12, atol=1e-12)


def test_the_estimator_filters_offline_as_online_and_needs_the_stamps():
    bag = read_gripper_bag(REAL_BAGS / 'complT1', 4)
    joints = bag.joints.copy()
    joints[1500:1510, 0, 1] = np.nan                      # dropped samples in the middle
    wrench_filter = lambda: output_filters(FOUR.name, 4, 'kalman')[0]  # noqa: E731
    batch, valid = WrenchEstimator(AnalyticalEstimate(FOUR), output_filter=wrench_filter()).estimate_batch(
        joints, stamps_ns=bag.stamps_ns)
    one = WrenchEstimator(AnalyticalEstimate(FOUR), output_filter=wrench_filter())
    for k in np.flatnonzero(valid):
        np.testing.assert_allclose(one.estimate_one(joints[k], stamp_ns=int(bag.stamps_ns[k])), batch[k],
                                   rtol=1e-12, atol=1e-12)
    assert not valid[1500:1510].any() and valid[1510]
    with pytest.raises(EstimatorError, match='needs each sample'):
        WrenchEstimator(AnalyticalEstimate(FOUR), output_filter=wrench_filter()).estimate_batch(joints)


def test_the_contact_forces_filter_offline_as_online_and_fingers_out_of_contact_read_zero():
    bag = read_gripper_bag(REAL_BAGS / 'interY1', 4)
    make = lambda: ContactForces(AnalyticalModel(FOUR), output_filter=output_filters(FOUR.name, 4, 'kalman')[1])  # noqa: E731
    batch = make().batch(bag.joints, bag.stamps_ns)
    raw = ContactForces(AnalyticalModel(FOUR)).batch(bag.joints)
    touching = AnalyticalModel(FOUR).finger_statics(bag.joints).in_contact
    stream = make()
    steps = [stream.step(bag.joints[k], int(bag.stamps_ns[k])) for k in range(len(bag.joints))]
    for quantity in range(3):
        np.testing.assert_allclose(np.array([s[quantity] for s in steps]), batch[quantity], rtol=1e-12, atol=1e-12)
        assert (~touching).any()
        np.testing.assert_array_equal(batch[quantity][~touching], 0.0)     # out of contact: zeros
        assert not np.array_equal(batch[quantity], raw[quantity])           # and filtered


def test_the_noise_fit_recovers_a_random_walk_and_a_white_noise():
    """The process noise q from a random walk plus white noise of another size (the slope cancels the white
    noise); r from a still signal with white noise. 200 000 samples: the variogram's mean
    squares carry a relative standard error of about 1 %, the fit within 10 %."""
    rng = np.random.default_rng(7)
    n, q, r = 200_000, np.array([4.0, 0.5, 0.01]), np.array([0.01, 0.2, 1e-4])
    walk = np.cumsum(rng.normal(0, np.sqrt(q * PERIOD_NS * 1e-9), (n, 3)), axis=0) + rng.normal(0, np.sqrt(r), (n, 3))
    still = np.full(n, -1)
    fitted_q, _ = fit_random_walk([(walk, stamps(n), still), (5.0 + rng.normal(0, np.sqrt(r), (n, 3)), stamps(n),
                                                              np.arange(n) // 50)])
    np.testing.assert_allclose(fitted_q * 2, q, rtol=0.1)            # the two recordings weigh alike
    _, fitted_r = fit_random_walk([(5.0 + rng.normal(0, np.sqrt(r), (n, 3)), stamps(n), np.arange(n) // 50)])
    np.testing.assert_allclose(fitted_r, r * 49 / 50, rtol=0.02)      # the window's variance, ddof 0


def test_the_shipped_noises_are_the_fit_on_the_nine_recordings():
    wrench, contacts = [], []
    for path in sorted(p for p in REAL_BAGS.iterdir() if p.is_dir()):
        result = estimate_bag(path, FOUR)
        still = still_samples(result.wrench)
        wrench.append((result.wrench, result.bag.stamps_ns, still))
        normal, tangential, squeeze = ContactForces(AnalyticalModel(FOUR)).batch(result.bag.joints)
        contacts += [(np.stack([normal[:, f], tangential[:, f], squeeze[:, f]], 1), result.bag.stamps_ns, still)
                     for f in range(4)]
    assert len(wrench) == 9
    shipped = KALMAN_NOISE['taislab_4f_compliant']
    for fitted, noise in ((fit_random_walk(wrench), shipped['wrench']),
                          (fit_random_walk(contacts), shipped['contact'])):
        np.testing.assert_allclose(fitted[0], noise[0], rtol=1e-3)
        np.testing.assert_allclose(fitted[1], noise[1], rtol=1e-3)


def test_bad_filters_are_refused_with_the_reason():
    with pytest.raises(FilterError, match='unknown filter'):
        make_filter('median')
    with pytest.raises(FilterError, match='window must be 1 to 1000'):
        make_filter('moving_average', 0)
    with pytest.raises(FilterError, match='positive, finite'):
        RandomWalkKalman([1.0, np.nan], [1.0, 1.0])
    with pytest.raises(FilterError, match="no Kalman noises fitted for gripper 'uma_2f_rigid'"):
        output_filters('uma_2f_rigid', 2, 'kalman')


def test_the_wrench_and_the_contact_forces_get_a_moving_average_of_the_same_window():
    wrench_filter, contact_filter = output_filters('taislab_4f_compliant', 4, 'moving_average', 5)
    assert (wrench_filter.kind, wrench_filter.window) == (contact_filter.kind, contact_filter.window) == (
        'moving_average', 5)
    assert [f.kind for f in output_filters('taislab_4f_compliant', 4, 'none')] == ['none', 'none']
