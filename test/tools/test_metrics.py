"""The metrics every acceptance figure is computed with, against values worked by hand."""
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from force_estimator.intent import KGF
from phri_tools.metrics import AxisMetrics, axis_metrics, format_table, intent_line, paired_samples, wrench_metrics


def test_axis_metrics_of_a_small_case_worked_by_hand():
    # errors 1, -1, 2, 0: RMSE sqrt(6/4), MAE 4/4
    m = axis_metrics([2.0, 1.0, 5.0, 4.0], [1.0, 2.0, 3.0, 4.0])
    assert m.rmse == pytest.approx(math.sqrt(1.5), abs=1e-15)
    assert m.mae == pytest.approx(1.0, abs=1e-15)
    # Pearson r: deviations (-1, -2, 2, 1) and (-1.5, -0.5, 0.5, 1.5): sum of products 5,
    # norms sqrt(10) and sqrt(5)
    assert m.correlation == pytest.approx(5 / math.sqrt(10 * 5), abs=1e-15)
    assert m.samples == 4


def test_correlation_is_one_for_any_positive_affine_copy_and_minus_one_mirrored():
    truth = np.array([0.3, -1.2, 4.0, 2.2, 0.0])
    assert axis_metrics(3.0 * truth + 7.0, truth).correlation == pytest.approx(1.0, abs=1e-12)
    assert axis_metrics(-0.5 * truth, truth).correlation == pytest.approx(-1.0, abs=1e-12)
    assert axis_metrics(truth, truth) == AxisMetrics(0.0, 0.0, pytest.approx(1.0, abs=1e-12), 5)


def test_only_samples_finite_in_both_count():
    estimate = [1.0, np.nan, 3.0, np.inf, 10.0]
    truth = [1.0, 5.0, np.nan, 2.0, 7.0]
    m = axis_metrics(estimate, truth)
    assert m.samples == 2                               # rows 0 and 4
    assert m.rmse == pytest.approx(math.sqrt(9 / 2)) and m.mae == pytest.approx(1.5)


def test_no_common_sample_or_no_spread_is_nan_not_an_error():
    empty = axis_metrics([np.nan, 1.0], [2.0, np.nan])
    assert empty.samples == 0 and all(math.isnan(v) for v in (empty.rmse, empty.mae, empty.correlation))
    flat = axis_metrics([2.0, 2.0, 2.0], [1.0, 2.0, 3.0])
    assert math.isnan(flat.correlation) and flat.rmse == pytest.approx(math.sqrt(2 / 3)) and flat.samples == 3


@given(arrays(float, st.integers(2, 40), elements=st.floats(-100, 100)),
       arrays(float, 40, elements=st.floats(-100, 100)))
def test_fuzz_axis_metrics_agree_with_numpy(truth, noise):
    estimate = truth + noise[:len(truth)]
    m = axis_metrics(estimate, truth)
    err = estimate - truth
    assert m.rmse == pytest.approx(np.sqrt(np.mean(err ** 2)), rel=1e-12, abs=1e-12)
    assert m.mae == pytest.approx(np.mean(np.abs(err)), rel=1e-12, abs=1e-12)
    assert m.mae <= m.rmse + 1e-12 and m.samples == len(truth)
    if estimate.std() > 1e-6 and truth.std() > 1e-6:
        assert m.correlation == pytest.approx(np.corrcoef(estimate, truth)[0, 1], abs=1e-9)


def test_wrench_metrics_are_per_axis_in_contract_order():
    truth = np.zeros((3, 3))
    estimate = np.array([[1.0, 0.0, 0.0], [1.0, 2.0, 0.0], [1.0, 2.0, 0.5]])
    metrics = wrench_metrics(estimate, truth)
    assert list(metrics) == ['force_x', 'force_z', 'torque_z']
    assert [m.mae for m in metrics.values()] == pytest.approx([1.0, 4 / 3, 0.5 / 3])


def test_format_table_shows_each_axis_with_its_unit_and_figures():
    metrics = {'force_x': AxisMetrics(1.23456, 0.5, 0.987654, 42),
               'torque_z': AxisMetrics(0.1, 0.05, float('nan'), 7)}
    lines = format_table([('ours', metrics)], width=10).splitlines()
    assert lines[0].split() == ['estimate', 'axis', 'unit', 'RMSE', 'MAE', 'r', 'samples']
    assert set(lines[1]) == {'-'} and len(lines[1]) == len(lines[0])
    assert lines[2].split() == ['ours', 'force_x', 'N', '1.235', '0.500', '0.988', '42']
    assert lines[3].split() == ['ours', 'torque_z', 'N·m', '0.100', '0.050', 'nan', '7']


def test_intent_line_reports_the_scores_in_percent_degrees_and_newtons():
    truth = np.array([[5.0, 0.0, 0], [-5.0, 0.0, 0], [0.0, 5.0, 0], [0.5, 0.5, 0]])   # last: below 2 N
    estimate = np.array([[4.0, 0.0, 0], [5.0, 0.0, 0], [0.0, 6.0, 0], [9.0, 9.0, 0]])
    line = intent_line('ours', estimate, truth, width=6)
    # 3 samples push; lateral 2, one with the wrong sign; sectors right 2 of 3; angle errors
    # 0, 180, 0 degrees; magnitude errors 1, 0, 1 N
    assert line.startswith('ours  binary  50.0 %   4-way  66.7 %   angle  60.0 deg')
    assert f'magnitude  0.67 N ({(2 / 3) / KGF:.2f} kgf)' in line and line.endswith('n=3')


def test_paired_samples_counts_rows_finite_on_every_axis_of_both():
    estimate = np.array([[1.0, 2, 3], [np.nan, 2, 3], [1, 2, 3], [1, 2, 3], [1, 2, 3]])
    truth = np.array([[0.0, 0, 0], [0, 0, 0], [0, np.inf, 0], [0, 0, 0], [np.nan, np.nan, np.nan]])
    assert paired_samples(estimate, truth) == 2                     # rows 0 and 3


def test_integer_input_is_taken_as_the_numbers_it_holds():
    # large integers: squared as floats, not wrapped round as int64 would
    m = axis_metrics(np.array([4_000_000_000, 0]), np.array([0, 0]))
    assert m.rmse == pytest.approx(4e9 / math.sqrt(2)) and m.mae == pytest.approx(2e9)
    m = axis_metrics(np.array([0, 0]), np.array([4_000_000_000, 0]))
    assert m.rmse == pytest.approx(4e9 / math.sqrt(2))


def test_intent_line_aligns_its_label_in_26_columns_by_default():
    truth = estimate = np.array([[5.0, 0.0, 0.0]] * 3)
    assert intent_line('x', estimate, truth).startswith('x' + ' ' * 25 + 'binary')
