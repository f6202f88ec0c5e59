"""Leave-one-recording-out evaluation: a recording never feeds its own test."""
import dataclasses
import subprocess
import sys

import numpy as np
import pytest

from force_estimator.intent import intent_scores
from force_estimator.training import cross_validate
from gripper_model.description import load_description
from phri_tools.recordings import load_recordings
from test.support.paths import REPO

TWO_FINGER_BAGS = [REPO / 'bags' / 'synthetic' / 'uma_2f_cross_full',
                   REPO / 'bags' / 'synthetic' / 'uma_2f_circle_ideal']


def test_each_recording_is_estimated_by_a_model_that_never_saw_it():
    description = load_description('uma_2f_rigid')
    recordings = load_recordings(TWO_FINGER_BAGS, description)
    assert all(r.current is not None for r in recordings)      # the 2-finger bags carry servo data
    predictions, models = cross_validate(recordings, description, 'learned')
    for r in recordings:
        assert r.name not in models[r.name].training['recordings']
        assert models[r.name].spec.actuators                   # current and PWM among the features
        assert predictions[r.name].shape == r.truth.shape and np.isfinite(predictions[r.name]).all()


def test_phri_evaluate_cv_prints_the_comparison_and_intent_tables():
    run = subprocess.run([sys.executable, '-m', 'phri_live.cli', 'evaluate', '--cv', '--gripper',
                          'uma_2f_rigid', '--methods', 'learned', *map(str, TWO_FINGER_BAGS)],
                         cwd=REPO, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert 'leave-one-recording-out over 2 recordings of uma_2f_rigid' in run.stdout
    assert [line.split()[0] for line in run.stdout.splitlines() if 'binary' in line and '%' in line] == ['learned']
    assert 'uma_2f_cross_full' in run.stdout


def test_intent_scores_of_a_perfect_and_of_a_mirrored_estimate():
    angle = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    truth = np.stack([5 * np.cos(angle), 5 * np.sin(angle), np.zeros_like(angle)], axis=1)
    perfect = intent_scores(truth, truth)
    assert perfect.binary_accuracy == 1.0 and perfect.four_way_accuracy == 1.0
    assert perfect.angle_error_deg < 1e-12 and perfect.magnitude_error_n < 1e-12
    mirrored = intent_scores(truth * [-1, 1, 1], truth)       # left and right swapped
    assert mirrored.binary_accuracy == 0.0 and mirrored.magnitude_error_n == 0.0


def test_intent_scores_do_not_see_a_mirrored_z_axis_nor_the_angle_of_a_zero():
    """Mirroring Z in both the estimate and the truth (a sign convention) changes no score
    but the names of +Z and −Z; an estimate of exactly zero has no direction and stays out
    of the angle error."""
    rng = np.random.default_rng(3)
    truth = np.column_stack([rng.normal(0, 5, 500), rng.normal(0, 5, 500), np.zeros(500)])
    estimate = truth + rng.normal(0, 2, truth.shape)
    estimate[::7] = 0.0                                     # an open hand reads zero
    mirror = np.array([1.0, -1.0, 1.0])
    plain = intent_scores(estimate, truth)
    up, down = plain.direction_accuracy[1], plain.direction_accuracy[3]
    swapped = (plain.direction_accuracy[0], down, plain.direction_accuracy[2], up)   # +Z and −Z trade names
    assert intent_scores(estimate * mirror, truth * mirror) == dataclasses.replace(plain, direction_accuracy=swapped)
    directed = intent_scores(estimate, truth).angle_error_deg
    kept = np.ones(500, bool)
    kept[::7] = False
    only_directed = intent_scores(estimate[kept], truth[kept])
    assert directed == pytest.approx(only_directed.angle_error_deg, rel=1e-12)


def test_a_withheld_intent_is_a_miss_in_every_direction_not_a_push_along_x():
    """An estimate of exactly zero (no intent published) has no direction. Scored as the
    sector of angle 0 it had counted as a push along +X, right whenever the person pushed
    that way; it is a miss in each of Table 3's four directions, and counted as one."""
    truth = np.array([[5.0, 0.0, 0.0], [0.0, 5.0, 0.0], [-5.0, 0.0, 0.0], [0.0, -5.0, 0.0]])
    none = intent_scores(np.zeros_like(truth), truth)
    assert none.four_way_accuracy == 0.0 and none.binary_accuracy == 0.0
    assert none.direction_accuracy == (0.0, 0.0, 0.0, 0.0) and none.undirected == 1.0
    right = intent_scores(0.5 * truth, truth)
    assert right.four_way_accuracy == 1.0 and right.direction_accuracy == (1.0, 1.0, 1.0, 1.0)
    assert right.undirected == 0.0
    missed_up = truth.copy()
    missed_up[1] = 0.0
    one_missed = intent_scores(missed_up, truth)
    assert one_missed.four_way_accuracy == 0.75 and one_missed.undirected == 0.25
    assert one_missed.direction_accuracy == (1.0, 0.0, 1.0, 1.0)
