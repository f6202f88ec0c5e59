"""Random forest against SVR on the simulated 2-finger gripper, as the 2020 paper compares
them (its Fig. 8 and Table 3): servo current and PWM among the features.

Five simulated volunteers (seeds 11-15: a forearm and grasp each), alternating the paper's
cross and circle patterns, 30 s at 50 Hz each, full realism; leave-one-volunteer-out.
The bags are written to a temporary directory by the same code as `phri synth`.
"""
import contextlib
import io
import tempfile
from pathlib import Path

from gripper_driver.sim.simulator import Realism
from gripper_model.description import load_description
from phri_live.cli import main as phri
from phri_tools.synth import simulate, write_bag

from .common import write_results

VOLUNTEERS = [(11, 'cross'), (12, 'circle'), (13, 'cross'), (14, 'circle'), (15, 'cross')]


def main():
    description = load_description('uma_2f_rigid')
    with tempfile.TemporaryDirectory() as tmp:
        bags = []
        for seed, profile in VOLUNTEERS:
            path = Path(tmp) / f'volunteer{seed}_{profile}'
            write_bag(path, simulate(description, profile, seed, Realism.full(), 30.0, 50.0))
            bags.append(str(path))
        lines = []
        for regressor in ('forest', 'svr'):
            out = io.StringIO()
            with contextlib.redirect_stdout(out):
                phri(['evaluate', '--cv', '--gripper', 'uma_2f_rigid', '--methods', 'learned',
                      '--regressor', regressor, *bags])
            lines += [f'## {regressor}', '', f'`phri evaluate --cv --gripper uma_2f_rigid --methods learned '
                      f'--regressor {regressor} BAGS...`', '', '```', out.getvalue().rstrip(), '```', '']
    write_results('learned_2f', 'Random forest and SVR on the simulated 2-finger gripper', [
        'Volunteers (seed, pattern): ' + ', '.join(f'{s} {p}' for s, p in VOLUNTEERS)
        + '; 30 s at 50 Hz, full realism.', '', *lines])


if __name__ == '__main__':
    main()
