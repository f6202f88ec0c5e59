"""Grasp simulator benchmark: speed against real time, and the analytical estimator's
error on the synthetic bags.

    .venv/bin/python -m bench.sim [--seconds 20] [--output bench/results/sim.md]

Speed: wall time of `GraspSimulator.step` over a whole profile at 100 Hz (settling of the
first grasp excluded and reported apart), per gripper and realism. Accuracy: `phri
evaluate`'s metrics (the analytical estimator, as the node runs it) on every 4-finger bag
in bags/synthetic/.
"""
import argparse
import datetime
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

from gripper_driver.sim import GraspSimulator, Realism
from gripper_model.description import load_description
from msg_conventions import names
from phri_tools.metrics import wrench_metrics
from phri_tools.offline import estimate_bag
from phri_tools.plotting import plot_wrenches

from .common import REPO

RATE = 100.0


def time_run(gripper: str, profile: str, realism: Realism, seconds: float, seed: int = 1):
    description = load_description(gripper)
    start = time.perf_counter()
    sim = GraspSimulator(description, profile, seed, realism, duration=seconds, rate_hz=RATE)
    settle = time.perf_counter() - start
    n = int(seconds * RATE)
    start, cpu_start = time.perf_counter(), time.process_time()
    for k in range(n):
        sim.step(k / RATE)
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu_start
    return dict(gripper=gripper, profile=profile, realism=realism.label(), samples=n,
                wall=wall, cpu=cpu, settle=settle, factor=seconds / wall, cpu_factor=seconds / cpu,
                per_sample_ms=1e3 * cpu / n, iterations=sim.iterations / n)


def speed_table(seconds: float):
    rows = []
    for gripper in ('taislab_4f_compliant', 'uma_2f_rigid'):
        for realism in (Realism.ideal(), Realism.full()):
            for profile in ('cross', 'twist' if gripper.startswith('taislab') else 'circle'):
                rows.append(time_run(gripper, profile, realism, seconds))
    lines = ['| gripper | profile | realism | samples | wall [s] | × real time (wall) | CPU [s] '
             '| × real time (CPU) | CPU ms / sample | Newton iterations / sample | first grasp settle [s] |',
             '|---|---|---|---|---|---|---|---|---|---|---|']
    for r in rows:
        lines.append(f"| {r['gripper']} | {r['profile']} | {r['realism']} | {r['samples']} | {r['wall']:.2f} | "
                     f"**{r['factor']:.1f}** | {r['cpu']:.2f} | **{r['cpu_factor']:.1f}** | {r['per_sample_ms']:.2f} | "
                     f"{r['iterations']:.2f} | {r['settle']:.2f} |")
    return rows, '\n'.join(lines)


PLOTTED = ('taislab_4f_push_x_full', 'taislab_4f_twist_full')


def accuracy_table(figure_dir: Path):
    """Metrics rows for every 4-finger synthetic bag, and a plot of the PLOTTED ones."""
    description = load_description('taislab_4f_compliant')
    lines = ['| bag | axis | truth range | RMSE | MAE | r | RMSE / range |', '|---|---|---|---|---|---|---|']
    for path in sorted((REPO / 'bags' / 'synthetic').glob('taislab_4f_*')):
        result = estimate_bag(path, description)
        truth = result.bag.wrench_at_samples(names.bag_topic(names.GROUND_TRUTH_WRENCH))
        if path.name in PLOTTED:
            t = (result.bag.stamps_ns - result.bag.stamps_ns[0]) * 1e-9
            plot_wrenches(figure_dir / f'sim_{path.name}.png', t,
                          {'analytical (ours)': result.wrench, 'ground truth': truth},
                          title=f'{path.name}: analytical estimate against the simulator\'s truth')
        metrics = wrench_metrics(result.wrench, truth)
        for i, (axis, m) in enumerate(metrics.items()):
            spread = float(np.ptp(truth[:, i]))
            lines.append(f'| {path.name} | {axis} | {spread:.3f} | {m.rmse:.3f} | {m.mae:.3f} | '
                         f'{m.correlation:.3f} | {m.rmse / spread:.1%} |')
    return '\n'.join(lines)


def _grasp_statistics(paths, description):
    """Pooled 5 / 50 / 95 % of θa, θ1, θ2 [deg] and the estimator's τa [N·m], grasped samples only."""
    from force_estimator.analytical import AnalyticalModel
    from phri_tools.bagio import read_gripper_bag
    joints = np.concatenate([read_gripper_bag(p, description.n_fingers).joints.reshape(-1, 3) for p in paths])
    joints = joints[np.isfinite(joints).all(1) & (joints[:, 2] >= description.contact_threshold)]
    tau = AnalyticalModel(description).finger_statics(joints[:, None, :]).actuator_torque.ravel()
    values = np.column_stack([np.degrees(joints), tau])
    return np.percentile(values, [5, 50, 95], axis=0)


def realism_table():
    """The simulated grasp next to the real recordings' (4-finger gripper)."""
    description = load_description('taislab_4f_compliant')
    real = sorted(p for p in (REPO / 'bags' / 'real').iterdir() if p.is_dir())
    synthetic = sorted((REPO / 'bags' / 'synthetic').glob('taislab_4f_*_full'))
    lines = ['| recordings | θa [°] | θ1 [°] | θ2 [°] | τa [N·m] |', '|---|---|---|---|---|']
    for label, paths in (('bags/real (9 bags)', real), (f'bags/synthetic full ({len(synthetic)} bags)', synthetic)):
        p5, p50, p95 = _grasp_statistics(paths, description)
        cells = [f'{p50[i]:.1f} ({p5[i]:.1f}–{p95[i]:.1f})' if i < 3 else f'{p50[i]:.3f} ({p5[i]:.3f}–{p95[i]:.3f})'
                 for i in range(4)]
        lines.append(f'| {label} | ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=20.0, help='simulated seconds per run')
    parser.add_argument('--output', default=str(REPO / 'bench' / 'results' / 'sim.md'))
    args = parser.parse_args(argv)
    load_before = os.getloadavg()[0]
    _, speed = speed_table(args.seconds)
    load_after = os.getloadavg()[0]
    figure_dir = Path(args.output).parent
    accuracy = accuracy_table(figure_dir)
    realism = realism_table()
    cpu = next((line.split(':', 1)[1].strip() for line in Path('/proc/cpuinfo').read_text().splitlines()
                if line.startswith('model name')), platform.processor())
    text = f"""# Grasp simulator benchmark

Command: `.venv/bin/python -m bench.sim --seconds {args.seconds:g}`
Machine: {cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, numpy {np.__version__}
Date: {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC

## Speed

Each run simulates {args.seconds:g} s of a profile at 100 Hz, one `step()` per sample, on one core.
"× real time" = simulated seconds / wall seconds, and / CPU seconds of this process (aim: ≥ 10
for the 4-finger gripper). The machine is shared: its 1-minute load average was
{load_before:.1f} before and {load_after:.1f} after the runs (2 cores), so the wall figures are
lower than an idle machine gives; the CPU figures are what one core gives to this process.

{speed}

## Analytical estimator on the synthetic bags (4-finger gripper)

`phri evaluate` metrics of the analytical estimate against `ground_truth/wrench`, for every
`bags/synthetic/taislab_4f_*` bag (commands in bags/synthetic/README.md). On `ideal` bags
Fx and Tz are the estimator's own physics (errors ~1e-9); Fz is off by the estimator's Fz
sum (proximal minus distal z components, negated for REP 103; not the fingers' z balance) and by the palm's
share. On bags with friction, noise and the other effects on, the error is what those
effects cost the analytical model.

{accuracy}

Plots: {', '.join(f'[{name}](sim_{name}.png)' for name in PLOTTED)}.

## The simulated grasp beside the real one (4-finger gripper)

Median (5–95 %) over every finger and every grasped sample (θ2 ≥ the contact threshold) of
the joint angles and of the actuator torque τa the analytical model computes from them.

{realism}
"""
    Path(args.output).write_text(text)
    print(text)
    return 0


if __name__ == '__main__':
    sys.exit(main())
