"""Accuracy metrics of an estimate against ground truth, per wrench axis."""
from dataclasses import dataclass

import numpy as np

from force_estimator.intent import KGF, intent_scores
from msg_conventions.names import WRENCH_AXES, WRENCH_UNITS


@dataclass(frozen=True)
class AxisMetrics:
    rmse: float
    mae: float
    correlation: float
    samples: int


MIN_PAIRED_SAMPLES = 100     # 1 s at 100 Hz: fewer, and one outlier moves RMSE and r at will


def paired_samples(estimate: np.ndarray, truth: np.ndarray) -> int:
    """Samples where every axis of both the estimate and the ground truth is finite."""
    return int((np.isfinite(estimate).all(axis=1) & np.isfinite(truth).all(axis=1)).sum())


def axis_metrics(estimate: np.ndarray, truth: np.ndarray) -> AxisMetrics:
    """RMSE, MAE and Pearson correlation over the samples where both are finite."""
    estimate, truth = np.asarray(estimate, float), np.asarray(truth, float)
    both = np.isfinite(estimate) & np.isfinite(truth)
    e, t = estimate[both], truth[both]
    if e.size == 0:
        return AxisMetrics(np.nan, np.nan, np.nan, 0)
    err = e - t
    spread = e.std() * t.std()
    corr = float(np.mean((e - e.mean()) * (t - t.mean())) / spread) if spread > 0 else np.nan
    return AxisMetrics(float(np.sqrt(np.mean(err ** 2))), float(np.mean(np.abs(err))), corr, int(e.size))


def wrench_metrics(estimate: np.ndarray, truth: np.ndarray) -> dict[str, AxisMetrics]:
    """Per-axis metrics of (n, 3) arrays in WRENCH_AXES order."""
    return {axis: axis_metrics(estimate[:, i], truth[:, i]) for i, axis in enumerate(WRENCH_AXES)}



INTENT_HEADING = ('user intent (samples with |F| > 2 N in the X-Z plane): binary (sign of Fx), '
                  'four directions, continuous angle and magnitude error')


def intent_line(label: str, estimate: np.ndarray, truth: np.ndarray, width: int = 26) -> str:
    """One row of the 2020 paper's Table 3 for an (n, 3) estimate against ground truth."""
    s = intent_scores(estimate, truth)
    return (f'{label:<{width}}binary {100 * s.binary_accuracy:5.1f} %   4-way {100 * s.four_way_accuracy:5.1f} %'
            f'   angle {s.angle_error_deg:5.1f} deg   magnitude {s.magnitude_error_n:5.2f} N '
            f'({s.magnitude_error_n / KGF:.2f} kgf)   n={s.samples}')


def format_table(rows, width: int = 24) -> str:
    """rows: [(label, {axis: AxisMetrics})] -> an aligned text table."""
    header = f'{"estimate":<{width}}{"axis":<10}{"unit":<5}{"RMSE":>9}{"MAE":>9}{"r":>8}{"samples":>9}'
    lines = [header, '-' * len(header)]
    for label, metrics in rows:
        for axis, m in metrics.items():
            lines.append(f'{label:<{width}}{axis:<10}{WRENCH_UNITS[axis]:<5}{m.rmse:>9.3f}{m.mae:>9.3f}'
                         f'{m.correlation:>8.3f}{m.samples:>9d}')
    return '\n'.join(lines)
