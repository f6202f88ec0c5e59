"""User-intent metrics of a force estimate (Ballesteros et al. 2020, Table 3).

The lateral force Fx and the approach force Fz form the force in the gripper's X-Z plane,
taken in polar form (ρ, θ). Over the samples where the person pushes (ground-truth
magnitude above `threshold`): binary intent is the sign of Fx (left/right), discrete
intent the 90° sector of θ (the four directions ±X, ±Z), continuous intent the mean
absolute angle error and magnitude error. An estimate of exactly zero (an open hand) has
no direction: it counts in the magnitude error, not in the angle error (its angle would
be 0 or 180° by the signs of its zeros, which a mirrored axis flips).
"""
from dataclasses import dataclass

import numpy as np

KGF = 9.80665   # N per kgf, the paper's unit


@dataclass(frozen=True)
class IntentScores:
    samples: int
    binary_accuracy: float       # fraction of samples with the right sign of Fx
    four_way_accuracy: float     # fraction with the right 90° sector
    angle_error_deg: float       # mean |θ_est − θ_true| where the estimate is not zero
    magnitude_error_n: float     # mean |ρ_est − ρ_true| [N]


def intent_scores(estimate: np.ndarray, truth: np.ndarray, threshold: float = 2.0) -> IntentScores:
    """estimate, truth: (n, 3) wrenches [Fx, Fz, Tz]; threshold in N."""
    est = estimate[:, 0] + 1j * estimate[:, 1]
    true = truth[:, 0] + 1j * truth[:, 1]
    pushing = np.isfinite(est) & np.isfinite(true) & (np.abs(true) > threshold)
    est, true = est[pushing], true[pushing]
    if est.size == 0:
        return IntentScores(0, np.nan, np.nan, np.nan, np.nan)
    sector = lambda z: np.round(np.angle(z) / (np.pi / 2)).astype(int) % 4  # noqa: E731
    lateral = np.abs(true.real) > threshold
    directed = est != 0
    binary = float(np.mean(np.sign(est.real[lateral]) == np.sign(true.real[lateral]))) \
        if lateral.any() else np.nan
    return IntentScores(
        samples=int(est.size),
        binary_accuracy=binary,
        four_way_accuracy=float(np.mean(sector(est) == sector(true))),
        angle_error_deg=float(np.degrees(np.mean(np.abs(np.angle(est[directed] / true[directed])))))
        if directed.any() else np.nan,
        magnitude_error_n=float(np.mean(np.abs(np.abs(est) - np.abs(true)))),
    )
