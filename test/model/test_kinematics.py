"""Finger kinematics: the vector form agrees with the papers' closed forms."""
import dataclasses

import numpy as np

from gripper_model.description import load_description
from gripper_model.kinematics import finger_points, five_bar_theta1, spring_lengths_closed_form
from phri_tools.bagio import read_gripper_bag
from test.support.paths import REAL_BAGS


def _real_grasp_samples():
    bag = read_gripper_bag(REAL_BAGS / 'interY1', 4)
    joints = bag.joints[bag.joints[:, :, 2].min(axis=1) > 0.1]   # every finger in contact
    return joints[..., 0], joints[..., 1], joints[..., 2]


def test_points_agree_with_eqs_1_and_2_on_real_grasps():
    geo = load_description('taislab_4f_compliant').geometry
    theta_a, theta_1, theta_2 = _real_grasp_samples()
    pts = finger_points(geo, theta_a, theta_1, theta_2)
    h, theta_h, c, theta_c, g, theta_g = spring_lengths_closed_form(geo, theta_a, theta_1, theta_2)
    np.testing.assert_allclose(np.abs(pts.p2), h, atol=1e-12)
    np.testing.assert_allclose(np.abs(pts.p2 - pts.p3), c, atol=1e-12)
    np.testing.assert_allclose(np.abs(pts.p3), g, atol=1e-12)
    # Angles compared on the unit circle (they may differ by 2π).
    np.testing.assert_allclose(np.exp(1j * theta_h), pts.p2 / h, atol=1e-12)
    np.testing.assert_allclose(np.exp(1j * theta_c), (pts.p2 - pts.p3) / c, atol=1e-12)
    # The elastic link is compressed in every real grasp (shorter than its 57 mm rest length).
    assert (c < 0.057).all()


def test_five_bar_closes_the_loop_the_recorded_finger_closes():
    """With the coupler length a real finger had at each instant, the five-bar solution
    returns the θ1 its encoder measured: the branch and the formula are the real ones."""
    geo = load_description('taislab_4f_compliant').geometry
    theta_a, theta_1, theta_2 = _real_grasp_samples()
    pts = finger_points(geo, theta_a, theta_1, theta_2)
    coupler = np.abs(pts.p2 - pts.p3)
    solved = np.empty_like(theta_1)
    for index in np.ndindex(theta_1.shape):
        rigid = dataclasses.replace(geo, c=float(coupler[index]))
        solved[index] = five_bar_theta1(rigid, theta_a[index], theta_2[index])
    np.testing.assert_allclose(np.angle(np.exp(1j * (solved - theta_1))), 0.0, atol=1e-9)


def test_five_bar_of_the_2f_gripper_closes_its_coupler_or_says_nan():
    geo = load_description('uma_2f_rigid').geometry
    # θa = π − γ folds the lever back onto the servo axis: |P3| = e − d = 2.8 mm, too short
    # for the 60 mm coupler to reach the crank (|P2| ≈ 45 mm), so the loop cannot close.
    theta_a = np.array([0.3, 0.8, np.pi - geo.gamma])
    theta_1 = five_bar_theta1(geo, theta_a, np.full(3, 0.5))
    assert np.isfinite(theta_1[:2]).all() and np.isnan(theta_1[2])
    pts = finger_points(geo, theta_a[:2], theta_1[:2], 0.5)
    np.testing.assert_allclose(np.abs(pts.p2 - pts.p3), geo.c, atol=1e-12)
