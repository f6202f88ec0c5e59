"""`phri estimate --filter` writes what the node publishes with that filter; `evaluate --cv`
refuses a filter (it compares the estimators unfiltered; bench.filter compares the filters)."""
import sys
from pathlib import Path

import numpy as np

from gripper_model.description import load_description
from phri_tools.bagio import read_gripper_bag
from phri_tools.offline import estimate_bag
from test.support import hostile
from test.support.paths import REAL_BAGS

PHRI = [Path(sys.executable).parent / 'phri']
BAG = REAL_BAGS / 'interZ1'


def test_estimate_with_a_filter_writes_the_filtered_wrench(tmp_path):
    out = tmp_path / 'out'
    run = hostile.run([*PHRI, 'estimate', '--filter', 'moving_average', '--filter-window', '4', BAG, out])
    assert run.returncode == 0, run.output
    written = read_gripper_bag(out, 4).wrench_at_samples('/gripper/interaction_wrench')
    expected = estimate_bag(BAG, load_description('taislab_4f_compliant'), output_filter='moving_average',
                            filter_window=4)
    unfiltered = estimate_bag(BAG, load_description('taislab_4f_compliant')).wrench
    np.testing.assert_allclose(written, expected.wrench, rtol=1e-12, atol=1e-12)
    assert np.nanmax(np.abs(written - unfiltered)) > 0.05


def test_cross_validation_refuses_a_filter_in_one_line():
    run = hostile.run([*PHRI, 'evaluate', '--cv', '--filter', 'kalman', BAG])
    assert run.returncode == 2, run.output
    assert 'Traceback' not in run.output
    lines = run.error_lines()
    assert len(lines) == 1 and '--filter is for one estimate' in lines[0], lines
