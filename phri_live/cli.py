"""`phri`: the offline command line (estimate, evaluate, demo, ...).

Each subcommand is a module function `add_arguments(parser)` + `run(args) -> int`; errors
the user can fix (a bag without the topic, a gripper that does not fit) print one line
and exit 2, never a traceback. Outputs are written whole or not at all (`atomic`): Ctrl-C
(exit 130) or a full disk leaves no partial file or bag, and says so.
"""
import argparse
import os
import signal
import sys
from pathlib import Path

import numpy as np

from force_estimator.estimator import METHODS, EstimatorError
from force_estimator.filters import FILTERS, MAX_WINDOW, FilterError
from force_estimator.learned import ModelFileError
from force_estimator.training import REGRESSOR_KINDS, TrainingError
from gripper_model.description import DescriptionError, load_description
from msg_conventions import names
from msg_conventions.params import load_spec
from phri_tools import synth
from phri_tools.atomic import OutputError, atomic_output, check_output
from phri_tools.bagio import BagError
from phri_tools.metrics import (
    INTENT_HEADING,
    MIN_PAIRED_SAMPLES,
    format_table,
    intent_line,
    paired_samples,
    wrench_metrics,
)
from phri_tools.progress import Progress
from phri_tools.reference import add_reference_options, reference_at_samples, reference_from_args

from . import play, record

USER_ERRORS = (BagError, DescriptionError, EstimatorError, FilterError, TrainingError, ModelFileError,
               OutputError)
PLOT_FORMATS = ('png', 'pdf', 'svg')


def _inputs(args, *paths) -> list:
    """Every file or bag a command reads: none of them may be its output."""
    named = [getattr(args, 'gripper', ''), getattr(args, 'model', ''), *paths]
    return [p for p in named if p and Path(p).exists()]


def _add_estimator_options(parser, default_method='analytical'):
    parser.add_argument('--gripper', default=names.DEFAULT_GRIPPER,
                        help='gripper description name or YAML path (default: %(default)s)')
    parser.add_argument('--method', default=default_method, choices=METHODS,
                        help='estimation method (default: %(default)s)')
    parser.add_argument('--model', default='', help='model file from `phri train`')
    parser.add_argument('--filter', default='none', choices=FILTERS,
                        help="the estimator's output filter, as its `filter` parameter (default: %(default)s)")
    parser.add_argument('--filter-window', type=int, default=load_spec('force_estimator').default('filter_window'),
                        metavar=f'1..{MAX_WINDOW}',
                        help='samples the moving average takes (default: %(default)s)')


def cmd_estimate(args) -> int:
    from phri_tools.offline import estimate_bag, write_estimate
    inputs = _inputs(args, args.in_bag)
    check_output(args.out_bag, inputs, args.force, 'dir')
    description = load_description(args.gripper)
    with Progress('phri estimate', 2) as bar:
        result = estimate_bag(args.in_bag, description, args.method, args.model, args.filter,
                              args.filter_window)
        bar.update(1, 'writing')
        with atomic_output(args.out_bag, inputs, args.force, 'dir') as staging:
            written = write_estimate(result, args.in_bag, staging, args.frame_id)
    print(f'{args.out_bag}: {written} wrenches for {len(result.valid)} joint_states samples '
          f'(dropped: {_drops(result.dropped)})')
    return 0


def evaluate_rows(bag, estimate, label: str, reference):
    """Metrics rows of one estimate and, where the bag has it, the baseline beside it, and the
    reference (`reference.Reference`: any topic and frame) at the joint samples, and what was
    done to it (a `ReferenceReport`)."""
    truth, done = reference_at_samples(bag.path, bag.stamps_ns, reference)
    estimates = {label: estimate}
    baseline = bag.wrench_at_samples(names.bag_topic(names.BASELINE_WRENCH))
    if baseline is not None:
        estimates['baseline (authors)'] = baseline
    return estimates, truth, done


def _recorded_estimate(path, topic: str, description):
    from phri_tools.bagio import read_gripper_bag
    bag = read_gripper_bag(path, description.n_fingers, description.name)
    estimate = bag.wrench_at_samples(topic)
    if estimate is None:
        raise BagError(f'{path}: no {topic} topic to evaluate (its WrenchStamped topics: '
                       f'{sorted(bag.wrenches) or "none"})')
    return bag, estimate


def cmd_evaluate(args) -> int:
    if args.cv and args.filter != 'none':
        raise FilterError('--filter is for one estimate; --cv compares the estimators unfiltered '
                          '(the filters held out: .venv/bin/python -m bench.filter)')
    if args.cv:
        from phri_tools.crossval import run_cross_validation
        return run_cross_validation(args)
    from phri_tools.offline import estimate_bag
    if args.plot:
        _check_plot(args)
    description = load_description(args.gripper)
    reference = reference_from_args(args)
    for path in args.bags:
        if args.topic:
            bag, estimate = _recorded_estimate(path, args.topic, description)
            label = args.topic
            dropped = {f'no {args.topic}': int((~np.isfinite(estimate).all(axis=1)).sum())}
        else:
            result = estimate_bag(path, description, args.method, args.model, args.filter,
                                  args.filter_window)
            bag, estimate, label = result.bag, result.wrench, f'{args.method} (ours)'
            dropped = dict(result.dropped)
        counts = f'{int(np.isfinite(estimate).all(axis=1).sum())} estimated, dropped: {_drops(dropped)}'
        estimates, truth, done = evaluate_rows(bag, estimate, label, reference)
        _check_paired(path, estimate, truth, dropped)
        print(f'\n{path} ({len(bag.stamps_ns)} samples, {counts})\n{done.line()}')
        width = max(26, *(len(name) + 2 for name in estimates))
        print(format_table([(name, wrench_metrics(e, truth)) for name, e in estimates.items()], width))
        print(INTENT_HEADING)
        for name, e in estimates.items():
            print(intent_line(name, e, truth, width))
        if args.plot:
            from phri_tools.plotting import plot_wrenches
            t = (bag.stamps_ns - bag.stamps_ns[0]) * 1e-9
            with atomic_output(args.plot, _inputs(args, *args.bags), args.force) as staging:
                plot_wrenches(staging, t, {'ground truth': truth, **estimates}, title=str(path),
                              file_format=Path(args.plot).suffix[1:].lower())
            print(f'plot: {args.plot}')
    return 0


def _drops(dropped: dict) -> str:
    return ', '.join(f'{n} {cause}' for cause, n in sorted(dropped.items()) if n) or 'none'


def _check_paired(path, estimate, truth, dropped: dict):
    """Metrics over too few samples mislead: refuse them, saying what was dropped and why."""
    paired = paired_samples(estimate, truth)
    if paired < MIN_PAIRED_SAMPLES:
        no_truth = int((np.isfinite(estimate).all(axis=1) & ~np.isfinite(truth).all(axis=1)).sum())
        raise BagError(f'{path}: only {paired} of {len(truth)} samples have both a finite estimate and '
                       f'ground truth, at least {MIN_PAIRED_SAMPLES} are needed for metrics (dropped: '
                       f'{_drops(dropped)}; {no_truth} estimated without ground truth)')


def _check_plot(args):
    if len(args.bags) > 1:
        raise BagError('--plot draws one bag; name a single bag with it')
    if Path(args.plot).suffix[1:].lower() not in PLOT_FORMATS:
        raise OutputError(f'{args.plot}: --plot writes {", ".join(PLOT_FORMATS)}; name a file ending so')
    check_output(args.plot, _inputs(args, *args.bags), args.force)


def cmd_train(args) -> int:
    from force_estimator.learned import save_model
    from force_estimator.training import fit
    from phri_tools.recordings import load_recordings
    inputs = _inputs(args, *args.bags)
    check_output(args.output, inputs, args.force)
    description = load_description(args.gripper)
    with Progress('phri train', len(args.bags) + 1) as bar:
        recordings = load_recordings(args.bags, description, reference_from_args(args), report=print,
                                     progress=bar.part(len(args.bags), 'reading'))
        bar.update(len(args.bags), 'fitting')
        model = fit(recordings, description, args.method, args.regressor, args.seed)
    with atomic_output(args.output, inputs, args.force) as staging:
        save_model(staging, model, {'training': model.training})
    dropped = _drops(model.training['dropped'])
    print(f'{args.output}: {args.method} model ({model.training["regressor"]}) of {description.name}, '
          f'{len(model.spec.names())} features, trained on {model.training["samples"]} grasp samples '
          f'of {len(recordings)} recordings (dropped: {dropped})')
    return 0


def cmd_demo(args) -> int:
    if args.bag:
        from .demo import run_demo
        return run_demo(args)
    from .live_demo import run_live
    return run_live(args)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog='phri', description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest='command', required=True)

    p = sub.add_parser('estimate', help='write IN_BAG plus /gripper/interaction_wrench to OUT_BAG')
    _add_estimator_options(p)
    p.add_argument('--frame-id', default=names.DEFAULT_FRAME)
    p.add_argument('--force', action='store_true', help='replace OUT_BAG if it exists')
    p.add_argument('in_bag')
    p.add_argument('out_bag')
    p.set_defaults(func=cmd_estimate)

    p = sub.add_parser('evaluate', help='RMSE / MAE / correlation against ground_truth/wrench')
    _add_estimator_options(p)
    p.add_argument('--plot', metavar='FILE.png', help='draw estimate, baseline and ground truth '
                   f'({", ".join(PLOT_FORMATS)})')
    p.add_argument('--force', action='store_true', help='replace the --plot file if it exists')
    p.add_argument('--topic', default='', metavar='TOPIC',
                   help='evaluate the WrenchStamped estimate recorded on TOPIC in each bag (e.g. '
                        '/gripper/interaction_wrench from the node or `phri estimate`) instead of '
                        'estimating')
    p.add_argument('--cv', action='store_true',
                   help='compare --methods leave-one-recording-out instead (models trained here)')
    p.add_argument('--methods', default='analytical,learned,hybrid',
                   help='with --cv: comma-separated methods (default: %(default)s)')
    p.add_argument('--regressor', default=None, choices=REGRESSOR_KINDS,
                   help='with --cv: the learned models\' regressor (default: forest for learned, '
                        'linear for hybrid)')
    p.add_argument('--importance', action='store_true',
                   help='with --cv: a permutation feature-importance table (held-out recordings)')
    p.add_argument('--seed', type=int, default=0)
    add_reference_options(p)
    p.add_argument('bags', nargs='+')
    p.set_defaults(func=cmd_evaluate)

    p = sub.add_parser('train', help='fit a learned or hybrid model on bags with ground truth')
    p.add_argument('--gripper', default=names.DEFAULT_GRIPPER,
                   help='gripper description name or YAML path (default: %(default)s)')
    p.add_argument('--method', default='hybrid', choices=('learned', 'hybrid'))
    p.add_argument('--regressor', default=None, choices=REGRESSOR_KINDS,
                   help='learned: the model; hybrid: the stage after the linear one, or linear for '
                        'none (default: forest for learned, linear for hybrid)')
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--output', required=True, metavar='MODEL', help='model file to write (.npz)')
    p.add_argument('--force', action='store_true', help='replace MODEL if it exists')
    add_reference_options(p)
    p.add_argument('bags', nargs='+')
    p.set_defaults(func=cmd_train)

    p = sub.add_parser('synth', help='simulate a grasp and write a bag with ground truth')
    synth.add_arguments(p)
    p.set_defaults(func=synth.run)

    # Live topics: their own modules (rclpy is imported only when they run).
    p = sub.add_parser('record', help='record live topics into a bag until Ctrl-C')
    record.add_arguments(p)
    p.set_defaults(func=record.run)
    p = sub.add_parser('play', help='republish a bag with its recorded timing and QoS')
    play.add_arguments(p)
    p.set_defaults(func=play.run)

    p = sub.add_parser('demo', help='the live closed loop: the simulated Panda and person (arm_sim) and gripper '
                       'around the three nodes; --bag: replay a real recording through the force_estimator node')
    p.add_argument('--bag', default=None, help='replay this bag instead (e.g. bags/real/interT1)')
    p.add_argument('--speed', type=float, default=4.0, help='replay speed factor (default: %(default)s)')
    p.add_argument('--seconds', type=float, default=14.0,
                   help="live: how long the person's task runs (default: %(default)s, the whole 'guide' task)")
    p.add_argument('--pipeline', action='store_true',
                   help='live: run the chain as the one gripper_pipeline process (and arm_sim) instead of three')
    p.add_argument('--no-view', action='store_true', help='live: without gripper_view (markers, Foxglove server)')
    p.add_argument('--view-port', type=int, default=8765,
                   help="live: gripper_view's Foxglove port (default: %(default)s)")
    p.add_argument('--plot', default='out/demo.png', help='where to write the plot')
    p.set_defaults(func=cmd_demo)
    return parser


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    np.seterr(all='ignore')
    signal.signal(signal.SIGTERM, _interrupt)     # a kill cleans up like Ctrl-C
    try:
        return args.func(args)
    except USER_ERRORS as exc:
        print(f'phri {args.command}: error: {exc}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f'phri {args.command}: interrupted; no output was written', file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader went away (`phri evaluate ... | head`): stop quietly, as the Python
        # documentation recommends (stdout pointed at devnull so its final flush is silent).
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1


if __name__ == '__main__':
    sys.exit(main())
