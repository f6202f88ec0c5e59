"""User-intent metrics of a force estimate (Ballesteros et al. 2020, Table 3).

The lateral force Fx and the approach force Fz form the force in the gripper's X-Z plane,
taken in polar form (ρ, θ). Over the samples where the person pushes (ground-truth
magnitude above `threshold`): binary intent is the sign of Fx (left/right), discrete
intent the 90° sector of θ (the four directions ±X, ±Z; also per true direction, as
Table 3 lists them), continuous intent the mean absolute angle error and magnitude error.
An estimate of exactly zero (an open hand, or an intent below its threshold: the person
does not want to move) has no direction: it is a wrong direction in the binary and
four-way scores (a miss, counted also as `undirected`), it counts in the magnitude error,
not in the angle error (its angle would be 0 or 180° by the signs of its zeros, which a
mirrored axis flips). Scored before as the sector of angle 0, it had counted as a push
along +X, right whenever the person pushed that way.
"""
from dataclasses import dataclass

import numpy as np

from msg_conventions.params import load_spec

KGF = 9.80665   # N per kgf, the paper's unit


@dataclass(frozen=True)
class IntentScores:
    samples: int
    binary_accuracy: float       # fraction of samples with the right sign of Fx
    four_way_accuracy: float     # fraction with the right 90° sector (a zero estimate has none)
    angle_error_deg: float       # mean |θ_est − θ_true| where the estimate is not zero
    magnitude_error_n: float     # mean |ρ_est − ρ_true| [N]
    direction_accuracy: tuple = (np.nan,) * 4   # per true direction of DIRECTIONS, as Table 3 lists them
    undirected: float = np.nan   # fraction of the pushes whose estimate is exactly zero (no intent)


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
    right = directed & (sector(est) == sector(true))
    binary = float(np.mean(np.sign(est.real[lateral]) == np.sign(true.real[lateral]))) \
        if lateral.any() else np.nan
    per_direction = tuple(float(np.mean(right[sector(true) == k])) if np.any(sector(true) == k) else np.nan
                          for k in range(4))
    return IntentScores(
        samples=int(est.size),
        binary_accuracy=binary,
        four_way_accuracy=float(np.mean(right)),
        angle_error_deg=float(np.degrees(np.mean(np.abs(np.angle(est[directed] / true[directed])))))
        if directed.any() else np.nan,
        magnitude_error_n=float(np.mean(np.abs(np.abs(est) - np.abs(true)))),
        direction_accuracy=per_direction,
        undirected=float(np.mean(~directed)),
    )


# ------------------------------------------------------------------ the live intent
DIRECTIONS = ('+x', '+z', '-x', '-z')   # the four directions of Table 3, by 90° sector of θ
INTENT_THRESHOLD = load_spec('force_estimator').default('intent_threshold')   # [N] a weaker force is no intent


def intent_vector(wrench, threshold: float = INTENT_THRESHOLD) -> np.ndarray:
    """The person's intended force [Fx, Fz] in the X-Z plane, (..., 2) [N], from wrenches
    (..., 3) [Fx, Fz, Tz]: the estimate itself where its magnitude exceeds `threshold`, zero
    where it does not (the person does not want to move). What the `intent` topic carries."""
    force = np.asarray(wrench, dtype=float)[..., :2]
    moving = np.hypot(force[..., 0], force[..., 1]) > threshold
    return np.where(moving[..., None], force, 0.0)


def read_intent(vector):
    """Table 3's quantities of intent vectors (..., 2): (moving, direction, angle, magnitude):
    moving bool; direction the index into DIRECTIONS (-1 when not moving); angle θ = atan2(Fz,
    Fx) [rad]; magnitude ρ [N]."""
    vector = np.asarray(vector, dtype=float)
    magnitude = np.hypot(vector[..., 0], vector[..., 1])
    moving = magnitude > 0
    angle = np.arctan2(vector[..., 1], vector[..., 0])
    direction = np.where(moving, np.round(angle / (np.pi / 2)).astype(int) % 4, -1)
    return moving, direction, angle, magnitude


def moving_accuracy(estimate, truth, threshold: float = INTENT_THRESHOLD) -> float:
    """Fraction of samples whose 'wants to move' (|F| > threshold) the estimate gets right."""
    est = np.hypot(*np.asarray(estimate, float)[:, :2].T) > threshold
    true = np.hypot(*np.asarray(truth, float)[:, :2].T) > threshold
    ok = np.isfinite(np.asarray(estimate, float)[:, :2]).all(1) & np.isfinite(np.asarray(truth, float)[:, :2]).all(1)
    return float(np.mean(est[ok] == true[ok]))
