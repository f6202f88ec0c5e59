"""The person's wrench profiles as the simulator's table states them (profiles module)."""
import numpy as np
import pytest

from gripper_driver.sim.profiles import PROFILES, Profile, Pulse

DURATION, SEED = 30.0, 5
TREMOR = np.array([0.1, 0.1, 0.001])      # the largest tremor per axis [N, N, N·m]
T = np.linspace(0.0, DURATION, 30001)


def peaks(profile):
    """(axis, signed peak) of each pulse, from the wrench sampled at the pulse's middle."""
    out = []
    for pulse in profile.pulses:
        w = profile.sample(pulse.start + pulse.length / 2)
        axis = int(np.argmax(np.abs(w) / [1.0, 1.0, 0.1]))
        out.append(('xzt'[axis], float(w[axis])))
    return out


@pytest.mark.parametrize('name', PROFILES)
def test_every_profile_starts_quiet_stays_within_its_time_and_repeats_bit_for_bit(name):
    profile = Profile(name, DURATION, SEED)
    w = profile.sample(T)
    assert w.shape == (len(T), 3)
    assert np.all(np.abs(w[T < 1.0]) <= TREMOR + 1e-12)            # the 1 s lead-in: tremor only
    for pulse in profile.pulses:
        assert 1.0 <= pulse.start and pulse.start + pulse.length <= DURATION - 0.5 + 1e-9
    np.testing.assert_array_equal(w, Profile(name, DURATION, SEED).sample(T))
    assert not np.array_equal(w, Profile(name, DURATION, SEED + 1).sample(T))
    np.testing.assert_array_equal(profile.sample(T[1234]), w[1234])     # one sample as the batch


def test_hold_is_the_tremor_only():
    w = Profile('hold', DURATION, SEED).sample(T)
    assert np.all(np.abs(w) <= TREMOR + 1e-12) and np.abs(w[:, 0]).max() > 0.02


@pytest.mark.parametrize('name, axis, low, high', [
    ('push_x', 'x', 3.0, 8.0), ('twist', 't', 0.1, 0.3), ('push_z', 'z', 2.0, 6.0)])
def test_pushes_and_twists_alternate_on_their_axis_within_their_range(name, axis, low, high):
    profile = Profile(name, DURATION, SEED)
    found = peaks(profile)
    assert len(found) == int((DURATION - 1.5) / 2.5)                  # one every 2.5 s of the active time
    assert {a for a, _ in found} == {axis}
    signs = [np.sign(v) for _, v in found]
    assert signs == [(-1) ** k for k in range(len(found))]
    tremor = TREMOR['xzt'.index(axis)]
    assert all(low - tremor <= abs(v) <= high + tremor for _, v in found)


def test_cross_is_three_pushes_right_three_left_two_up_two_down():
    found = peaks(Profile('cross', DURATION, SEED))
    assert [(a, np.sign(v)) for a, v in found] == [('x', 1)] * 3 + [('x', -1)] * 3 + [('z', 1)] * 2 + [('z', -1)] * 2
    assert all(2.0 - 0.1 <= abs(v) <= 6.0 + 0.1 for _, v in found)


def test_circle_turns_the_force_in_the_x_z_plane_at_a_steady_magnitude():
    w = Profile('circle', DURATION, SEED).sample(T)
    middle = (T > 3.0) & (T < DURATION - 2.0)
    magnitude = np.hypot(w[middle, 0], w[middle, 1])
    assert 3.0 - 0.2 <= magnitude.min() and magnitude.max() <= 6.0 + 0.2
    assert np.ptp(magnitude) <= 0.3                                    # steady, up to the tremor
    angle = np.unwrap(np.arctan2(w[middle, 1], w[middle, 0]))
    turns = abs(angle[-1] - angle[0]) / (2 * np.pi)
    assert 0.25 * 24 <= turns <= 0.5 * 26                              # 0.25-0.5 turns a second


def test_pull_free_is_one_growing_pull_out_of_the_grasp():
    profile = Profile('pull_free', DURATION, SEED)
    (pulse,) = profile.pulses
    fz = profile.sample(T)[:, 1]
    peak = fz.max()
    assert 15.0 - 0.1 <= peak <= 25.0 + 0.1 and abs(pulse.wrench[0]) <= 5.0     # 15-25 N, sideways ±5 N
    rising = (T > 1.0) & (T < pulse.start + pulse.length / 2 - 0.1)
    assert np.all(np.diff(fz[rising]) > -0.01)                         # grows, up to the tremor


def test_an_unknown_profile_is_a_clear_error():
    with pytest.raises(ValueError, match="unknown profile 'dance'; expected one of"):
        Profile('dance', DURATION, SEED)


@pytest.mark.parametrize('name, n', [('push_x', 11), ('twist', 11), ('push_z', 11), ('cross', 10)])
def test_pulses_tile_the_active_time_one_to_a_slot(name, n):
    # The active time runs from the 1 s lead-in to 0.5 s before the end, cut into one equal
    # slot per pulse; each pulse lies within its own slot.
    profile = Profile(name, DURATION, SEED)
    slot = (DURATION - 1.0 - 0.5) / n
    assert len(profile.pulses) == n
    for k, pulse in enumerate(profile.pulses):
        assert 1.0 + k * slot - 1e-9 <= pulse.start
        assert pulse.start + pulse.length <= 1.0 + (k + 1) * slot + 1e-9
        assert 0.6 * slot - 1e-9 <= pulse.length <= 0.9 * slot + 1e-9


@pytest.mark.parametrize('name', PROFILES)
def test_every_profile_ends_quiet(name):
    w = Profile(name, DURATION, SEED).sample(T)
    assert np.all(np.abs(w[T >= DURATION - 0.5]) <= TREMOR + 1e-12)


def test_a_short_profile_still_alternates_once_each_way():
    for name in ('push_x', 'twist', 'push_z'):
        found = peaks(Profile(name, 5.0, SEED))
        assert [np.sign(v) for _, v in found] == [1.0, -1.0], name


def test_peaks_and_the_circle_s_start_span_their_whole_ranges_over_seeds():
    cross = [abs(v) for seed in range(8) for _, v in peaks(Profile('cross', DURATION, seed))]
    assert min(cross) < 2.5 and max(cross) > 5.5                      # 2-6 N
    starts = [Profile('circle', DURATION, seed).circle[3] for seed in range(20)]
    assert min(starts) < 0.5 * np.pi and max(starts) > 1.5 * np.pi     # any angle of the turn


def test_the_circle_ramps_up_within_a_second_of_its_start():
    profile = Profile('circle', DURATION, SEED)
    start, amplitude = profile.circle[:2]
    w = profile.sample(np.array([start + 1.0, start + 0.5]))
    magnitude = np.hypot(w[:, 0], w[:, 1])
    assert abs(magnitude[0] - amplitude) <= np.hypot(*TREMOR[:2])
    assert abs(magnitude[1] - 0.5 * amplitude) <= np.hypot(*TREMOR[:2])


def test_a_pulse_is_a_raised_cosine_of_its_length():
    pulse = Pulse(2.0, 1.0, np.array([4.0, 0.0, 0.0]))
    t = np.array([1.0, 2.0, 2.25, 2.5, 2.75, 3.0, 4.0])
    np.testing.assert_allclose(pulse.at(t)[:, 0], [0.0, 0.0, 2.0, 4.0, 2.0, 0.0, 0.0], atol=1e-12)
    profile = Profile('pull_free', DURATION, SEED)
    (pull,) = profile.pulses
    middle = pull.start + pull.length / 2
    assert np.all(np.abs(profile.sample(middle) - pull.at(middle)) <= TREMOR + 1e-12)
