"""`phri demo --bag BAG`: a real recording through the force_estimator node over real DDS
(`phri demo` without a bag is the live closed loop: `live_demo`).

Starts the node in its own process, replays the bag's joint_states at `--speed` times the
recorded pace, collects every interaction_wrench, then prints the metrics of the node's
estimate and the authors' against ground truth, and writes a plot.
"""
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np

from gripper_model.description import load_description
from msg_conventions import names
from msg_conventions.pairing import values_at
from phri_tools.atomic import atomic_output
from phri_tools.bagio import BagError, read_gripper_bag

DEFAULT_BAG = Path('bags') / 'real' / 'interT1'   # from the repository root, as `make demo` runs


def _progress(done: int, total: int):
    """A progress bar redrawn at each whole percent."""
    if done != total and (100 * done // total) == (100 * (done - 1) // total):
        return
    width = 40
    filled = width * done // total
    sys.stderr.write(f'\rreplaying [{"#" * filled}{"." * (width - filled)}] {done}/{total}')
    if done == total:
        sys.stderr.write('\n')
    sys.stderr.flush()


def start_estimator(gripper: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, '-m', 'force_estimator.node', '--ros-args',
         '-r', f'__ns:={names.NAMESPACE}', '-p', f'gripper:={gripper}'])


def run_demo(args) -> int:
    from phri_tools.metrics import format_table, wrench_metrics
    from phri_tools.plotting import plot_wrenches

    from .replay import Replayer, joint_state_messages

    bag_path = Path(args.bag) if args.bag else DEFAULT_BAG
    description = load_description(names.DEFAULT_GRIPPER)
    bag = read_gripper_bag(bag_path, description.n_fingers, description.name)
    messages = joint_state_messages(bag_path)
    print(f'demo: {bag_path.name}, {len(messages)} samples '
          f'({(bag.stamps_ns[-1] - bag.stamps_ns[0]) * 1e-9:.1f} s recorded) at {args.speed}x, '
          f'ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID", "0")}')
    node = start_estimator(description.name)
    try:
        with Replayer() as replayer:
            if not replayer.wait_for_estimator():
                raise BagError('the force_estimator node did not come up within 20 s')
            result = replayer.replay(messages, speed=args.speed, progress=_progress)
    finally:
        node.send_signal(signal.SIGINT)
        node.wait(10)

    stamps = np.array(sorted(result.wrenches), dtype=np.int64)
    values = np.array([result.wrenches[s][:3] for s in stamps]).reshape(-1, 3)
    ours = values_at(bag.stamps_ns, stamps, values)
    truth = bag.wrench_at_samples(names.bag_topic(names.GROUND_TRUTH_WRENCH))
    baseline = bag.wrench_at_samples(names.bag_topic(names.BASELINE_WRENCH))
    print(f'received {len(stamps)} wrenches for {len(messages)} samples in {result.seconds:.1f} s; '
          f'node exit code {node.returncode}')
    rows = [('force_estimator node', wrench_metrics(ours, truth))]
    if baseline is not None:
        rows.append(('baseline (authors)', wrench_metrics(baseline, truth)))
    print(format_table(rows))
    t = (bag.stamps_ns - bag.stamps_ns[0]) * 1e-9
    Path(args.plot).parent.mkdir(parents=True, exist_ok=True)
    # the demo's own plot, remade by every run: replaced (whole), never an input
    with atomic_output(args.plot, [bag_path], force=True) as staging:
        plot_wrenches(staging, t, {'ground truth': truth, 'baseline (authors)': baseline,
                                   'force_estimator node': ours}, title=f'{bag_path.name}: interaction wrench',
                      file_format=Path(args.plot).suffix[1:].lower() or None)
    print(f'plot: {Path(args.plot).resolve()}')
    return 0 if len(stamps) == len(messages) and node.returncode == 0 else 1
