"""The forearm's pose in the grasp (the estimator's `limb_pose`) against the simulator's
truth, beside Table I of Liarokapis & Dollar 2016 (random forests from contact forces:
89.8-97.7 %).

Data: `phri synth` bags of the 4-finger gripper, full realism (servo dynamics, joint
friction, the pads' friction on the skin, noise, quantisation, a person drawn per seed),
six profiles (push_x, twist, push_z, cross, circle, pull_free) x three seeds (31-33),
12 s at 100 Hz, written and read back as bags; the truth is their `ground_truth/limb_pose`
(the forearm's displacement from its rest grasp).

Estimates:
- analytical (the node's default, force_estimator/limb_pose.py): the section fitted to the
  pads' contact points; nothing is trained, so every bag is held out;
- random forest as the paper's (10 trees, min leaf 5) on the contact forces, here the
  analytical model's eight pad forces and their change from the grasp (the gripper has no
  tactile sensors: its joints are its sensors), predicting (x, z, φ); three schemes: the
  paper's 5-fold cross-validation over samples (shuffled: neighbouring samples of one run
  land in both folds, so it flatters), held out by seed (train on two persons, test on the
  third), held out by profile (train on five profiles, test on the sixth).

Scores over the samples held by every finger: displacement RMSE |(x, z)| [mm], per axis,
φ [deg], and the paper's score 100 (1 − NMSE) % with NMSE = Σe² / Σ(d − mean d)², per axis
(— where the axis hardly moves: under 0.5 mm or 0.1° rms, nothing for NMSE to score) and
of the displacement (x, z) together.
"""
import math
import tempfile
from pathlib import Path

import numpy as np
from sklearn.ensemble import RandomForestRegressor

from force_estimator.analytical import AnalyticalModel
from force_estimator.limb_pose import LimbPose
from gripper_driver.sim import Realism, SimulationError
from gripper_model.description import load_description
from msg_conventions import names
from phri_tools.bagio import header_stamp_ns, read_gripper_bag, read_topics
from phri_tools.synth import simulate, write_bag

from .common import best_per_call, write_results

GRIPPER = load_description('taislab_4f_compliant')
PROFILES = ('push_x', 'twist', 'push_z', 'cross', 'circle', 'pull_free')
SEEDS = (31, 32, 33)
PAPER = ('| Liarokapis & Dollar 2016, Table I (T42 hands, tactile forces, 5-fold CV) | | | | | '
         '95.6 %, 97.7 % (symmetric grasps); 94.4 %, 89.8 % (non-symmetric) |')


def synth_bag(directory: Path, profile: str, seed: int) -> Path:
    path = directory / f'{profile}_{seed}'
    write_bag(path, simulate(GRIPPER, profile, seed, Realism.full(), 12.0, 100.0))
    return path


def read_truth(path: Path):
    """(stamps, (n, 3) [x, z, φ]) of ground_truth/limb_pose."""
    topic = names.bag_topic(names.GROUND_TRUTH_LIMB_POSE)
    _, rows = read_topics(path, lambda t, _: t == topic)
    poses = [m for _, m in rows[topic]]
    return (np.array([header_stamp_ns(m) for m in poses]),
            np.array([[m.pose.position.x, m.pose.position.z,
                       2 * math.atan2(m.pose.orientation.z, m.pose.orientation.w)] for m in poses]))


def load_runs(directory: Path):
    model = AnalyticalModel(GRIPPER)
    runs, failed = [], []
    for profile in PROFILES:
        for seed in SEEDS:
            try:
                path = synth_bag(directory, profile, seed)
            except SimulationError as exc:
                failed.append(f'{profile} seed {seed}: {exc}')
                continue
            bag = read_gripper_bag(path, GRIPPER.n_fingers)
            stamps, truth = read_truth(path)
            assert np.array_equal(stamps, bag.stamps_ns)
            statics = model.finger_statics(bag.joints)
            forces = np.concatenate([statics.proximal_force, statics.distal_force], axis=-1)
            estimate = LimbPose(model).batch(bag.joints)
            held = np.isfinite(estimate).all(axis=1)
            grasp = forces[held][:10].mean(axis=0)
            runs.append(dict(profile=profile, seed=seed, truth=truth, joints=bag.joints, analytical=estimate, held=held,
                             features=np.hstack([forces, forces - grasp])))
    return runs, failed


def forest():
    return RandomForestRegressor(n_estimators=10, min_samples_leaf=5, random_state=0, n_jobs=1)


def held_out(runs, group):
    """Each run's forest estimate from a forest trained on the runs of the other groups."""
    out = {}
    for key in sorted({group(r) for r in runs}):
        train = [r for r in runs if group(r) != key]
        x = np.vstack([r['features'][r['held']] for r in train])
        y = np.vstack([r['truth'][r['held']] for r in train])
        fitted = forest().fit(x, y)
        for r in runs:
            if group(r) == key:
                out[id(r)] = fitted.predict(r['features'])
    return out


def five_fold(runs):
    """The paper's 5-fold CV over all held samples, shuffled."""
    x = np.vstack([r['features'][r['held']] for r in runs])
    y = np.vstack([r['truth'][r['held']] for r in runs])
    fold = np.random.default_rng(0).permutation(len(x)) % 5
    prediction = np.empty_like(y)
    for k in range(5):
        prediction[fold == k] = forest().fit(x[fold != k], y[fold != k]).predict(x[fold == k])
    out, start = {}, 0
    for r in runs:
        n = int(r['held'].sum())
        full = np.full_like(r['truth'], np.nan)
        full[r['held']] = prediction[start:start + n]
        out[id(r)], start = full, start + n
    return out


# An axis that moves less than this (rms about its mean) has no motion to score by NMSE.
MOVES = np.array([0.5e-3, 0.5e-3, math.radians(0.1)])


def scores(truth, estimate):
    """(displacement RMSE [mm], (x, z) RMSE [mm], φ RMSE [deg], per-axis score 100 (1 − NMSE)
    [%] (NaN where the axis hardly moves), the overall (x, z) score, largest |(x, z)| [mm])."""
    ok = np.isfinite(estimate).all(axis=1)
    truth, error = truth[ok], estimate[ok] - truth[ok]
    rmse = np.sqrt(np.mean(error[:, :2] ** 2, axis=0)) * 1000
    spread = truth - truth.mean(axis=0)
    per_axis = 100 * (1 - np.sum(error ** 2, axis=0) / np.sum(spread ** 2, axis=0))
    per_axis = np.where(np.sqrt(np.mean(spread ** 2, axis=0)) > MOVES, per_axis, np.nan)
    overall = 100 * (1 - np.sum(error[:, :2] ** 2) / np.sum(spread[:, :2] ** 2))
    return (math.hypot(*rmse), rmse, math.degrees(np.sqrt(np.mean(error[:, 2] ** 2))), per_axis, overall,
            np.hypot(truth[:, 0], truth[:, 1]).max() * 1000)


def table(runs, estimates: dict):
    lines = ['| profile | largest displacement | displacement RMSE | x / z RMSE | φ RMSE | '
             'score x / z / φ | score (x, z) |',
             '|---|---|---|---|---|---|---|']
    for profile in PROFILES + ('all',):
        chosen = [r for r in runs if profile in ('all', r['profile'])]
        if not chosen:
            continue
        truth = np.vstack([r['truth'] for r in chosen])
        estimate = np.vstack([estimates[id(r)] for r in chosen])
        held = np.concatenate([r['held'] for r in chosen])
        estimate = np.where(held[:, None], estimate, np.nan)
        total, (rx, rz), phi, per_axis, overall, largest = scores(truth, estimate)
        axes = ' / '.join('—' if np.isnan(v) else f'{v:.1f} %' for v in per_axis)
        lines.append(f'| {profile} | {largest:.1f} mm | {total:.2f} mm | {rx:.2f} / {rz:.2f} mm | {phi:.3f}° | '
                     f'{axes} | {overall:.1f} % |')
    return lines


def main():
    with tempfile.TemporaryDirectory(prefix='bench_limb_pose_') as directory:
        runs, failed = load_runs(Path(directory))
    analytical = {id(r): r['analytical'] for r in runs}
    held = np.concatenate([r['held'] for r in runs])
    lines = [f'{len(runs)} bags, {sum(len(r["truth"]) for r in runs)} samples, '
             f'{100 * held.mean():.1f} % held by every finger (the estimate is defined there).', '']
    if failed:
        lines += ['Not simulated (no equilibrium: the grasp was lost): ' + '; '.join(failed) + '.', '']
    stream, sample = LimbPose(AnalyticalModel(GRIPPER)), runs[0]['joints'][600]
    per_sample = best_per_call(lambda: stream.step(sample), 2000)
    lines += [f'One sample (`LimbPose.step`, the node\'s call): {1e6 * per_sample:.0f} µs.', '']
    lines += ['Paper: ' + PAPER.split('|')[1].strip() + ': ' + PAPER.split('|')[-2].strip() + '.', '']
    sections = (('analytical (the default; nothing trained, every bag held out)', analytical),
                ('random forest, the paper\'s 5-fold CV over samples (flatters: neighbours in both folds)',
                 five_fold(runs)),
                ('random forest, held out by seed (person)', held_out(runs, lambda r: r['seed'])),
                ('random forest, held out by profile', held_out(runs, lambda r: r['profile'])))
    for title, estimates in sections:
        lines += [f'### {title}', ''] + table(runs, estimates) + ['']
    lines += [
        'Reading: the analytical fit follows the sideways displacement (x) to 0.1-0.2 mm, a',
        'score within the paper\'s range where the forearm moves sideways, and the yaw to',
        'about 0.1-0.3°; its weak axis is z (along the approach), which it misjudges by up to',
        'about 0.8 mm where the forearm hardly moves in z at all: the Coulomb friction of the',
        'passive joints (4 mN·m in the simulator, 0.2 N at a pad) is not in the frictionless',
        'pad forces and becomes 0.2 mm of tissue depth per pad (with the simulator\'s joint',
        'friction off, z is right to 0.06 mm on twist). pull_free, where the pads slide on the',
        'skin at their friction cone, is its worst case. A forest scored the paper\'s way',
        '(samples shuffled into folds) reaches the paper\'s range; held out by person or by',
        'profile, as an estimate must work in use, it is worse than the analytical fit: four to',
        'seven times in x and the yaw overall, three times in z (held out by profile it is better',
        'in z on five profiles and far worse on pull_free). The analytical estimate is the',
        'default; no learned one ships. A pull_free run whose forearm is pulled out of the grasp',
        'ends there in the simulator and is left out (listed above).',
    ]
    write_results('limb_pose', "The forearm's pose in the grasp against the simulator's truth "
                  '(Liarokapis & Dollar 2016, Table I)',
                  [__doc__.split('\n\n', 1)[1].strip(), ''] + lines)


if __name__ == '__main__':
    main()
