"""What the gripper's joints cannot tell: upper bounds on the accuracy any proprioceptive
correction can reach on the real recordings, and what the rest of the error follows.

1. Oracle linear fit: on each recording, the least-squares fit of the ground truth on the
   analytical wrench (its three axes and a constant), fitted on that recording itself. No
   honest model sees its test recording, so this bounds what a linear correction of the
   analytical estimate can do; the pooled RMSE is set against the authors' baseline.
2. Training error: the hybrid (as `phri train` makes it) fitted on all nine recordings and
   scored on them: what it reaches when the test recordings are its training data.
3. Arm motion: on the two recordings where the Panda moved (complY1, complT1), the share of
   the ground truth's departure from the analytical estimate that the arm's own motion
   (its pose and twist, logged in those bags, never seen by the gripper) explains linearly.
"""
import glob

import numpy as np

from force_estimator.analytical import AnalyticalModel
from force_estimator.training import REGRESSOR_KINDS, fit
from gripper_model.description import load_description
from msg_conventions.names import WRENCH_AXES
from phri_tools.bagio import header_stamp_ns, read_topics
from phri_tools.recordings import load_recordings

from .common import write_results


def oracle_linear_fit(recordings, model):
    lines = ['| recording | ' + ' | '.join(f'{a} analytical / oracle fit' for a in WRENCH_AXES) + ' |',
             '|---|---|---|---|']
    sq_oracle, sq_baseline, n = np.zeros(3), np.zeros(3), 0
    for r in recordings:
        an = model.wrench(r.joints)
        A = np.column_stack([an, np.ones(len(an))])
        fitted = A @ np.linalg.lstsq(A, r.truth, rcond=None)[0]
        rmse = lambda e: np.sqrt(np.mean(e ** 2, axis=0))  # noqa: E731
        a, o = rmse(an - r.truth), rmse(fitted - r.truth)
        lines.append(f'| {r.name} | ' + ' | '.join(f'{x:.3f} / {y:.3f}' for x, y in zip(a, o)) + ' |')
        sq_oracle += ((fitted - r.truth) ** 2).sum(axis=0)
        sq_baseline += ((r.baseline - r.truth) ** 2).sum(axis=0)
        n += len(an)
    oracle, baseline = np.sqrt(sq_oracle / n), np.sqrt(sq_baseline / n)
    lines += ['', '| pooled, all recordings | ' + ' | '.join(WRENCH_AXES) + ' |', '|---|---|---|---|',
              '| authors\' baseline | ' + ' | '.join(f'{v:.3f}' for v in baseline) + ' |',
              '| oracle linear fit | ' + ' | '.join(f'{v:.3f}' for v in oracle) + ' |',
              '| oracle / baseline | ' + ' | '.join(f'{v:.2f}' for v in oracle / baseline) + ' |']
    return lines


def training_error(recordings, description):
    lines = ['| hybrid, trained and scored on all nine | ' + ' | '.join(WRENCH_AXES) + ' |',
             '|---|---|---|---|']
    for regressor in REGRESSOR_KINDS:
        model = fit(recordings, description, 'hybrid', regressor)
        err = np.vstack([model.predict_batch(r.joints, r.current, r.pwm) - r.truth for r in recordings])
        base = np.vstack([r.baseline - r.truth for r in recordings])
        rmse = np.sqrt(np.mean(err ** 2, axis=0))
        ratio = rmse / np.sqrt(np.mean(base ** 2, axis=0))
        lines.append(f'| {regressor}: RMSE (/ baseline) | ' + ' | '.join(
            f'{v:.3f} ({q:.2f})' for v, q in zip(rmse, ratio)) + ' |')
    return lines


def arm_motion(path, stamps_ns):
    """The arm's lateral position, velocity, acceleration and yaw rate and its derivative,
    interpolated at the gripper's samples."""
    _, rows = read_topics(path, lambda topic, _: topic in ('/arm/ee_pose', '/arm/ee_twist'))
    pose = [(header_stamp_ns(m), m.pose.position.y) for _, m in rows['/arm/ee_pose']]
    twist = [(header_stamp_ns(m), m.twist.angular.z) for _, m in rows.get('/arm/ee_twist', [])]
    t = stamps_ns * 1e-9
    pose = np.array(pose)
    y = np.interp(t, pose[:, 0] * 1e-9, pose[:, 1])
    smooth = lambda v: np.convolve(v, np.ones(9) / 9, mode='same')  # noqa: E731
    vy = smooth(np.gradient(y, t))
    columns = {'position y': y, 'velocity y': vy, 'acceleration y': smooth(np.gradient(vy, t))}
    if twist:
        twist = np.array(twist)
        wz = np.interp(t, twist[:, 0] * 1e-9, twist[:, 1])
        columns |= {'yaw rate': wz, 'yaw acceleration': smooth(np.gradient(wz, t))}
    return columns


def explained_by_arm(recordings, model, paths):
    lines = ['| recording | axis | truth − analytical, RMS | left after a linear fit on the arm\'s '
             'motion | strongest correlate (r) |', '|---|---|---|---|---|']
    for r in recordings:
        if not r.name.startswith('compl'):
            continue
        motion = arm_motion(paths[r.name], r.stamps_ns)
        grasp = (r.joints[:, :, 2] >= model.description.contact_threshold).all(axis=1)
        residual = (r.truth - model.wrench(r.joints))[grasp]
        M = np.column_stack([v[grasp] for v in motion.values()] + [np.ones(grasp.sum())])
        for k in (0, 2):
            e = residual[:, k] - residual[:, k].mean()
            left = e - M @ np.linalg.lstsq(M, e, rcond=None)[0]
            corr = {name: np.corrcoef(v[grasp], e)[0, 1] for name, v in motion.items()}
            best = max(corr, key=lambda c: abs(corr[c]))
            lines.append(f'| {r.name} | {WRENCH_AXES[k]} | {np.sqrt(np.mean(e ** 2)):.3f} | '
                         f'{np.sqrt(np.mean(left ** 2)):.3f} | {best} ({corr[best]:+.2f}) |')
    return lines


def main():
    description = load_description('taislab_4f_compliant')
    paths = {p.rstrip('/').split('/')[-1]: p for p in sorted(glob.glob('bags/real/*/'))}
    recordings = load_recordings(list(paths.values()), description)
    model = AnalyticalModel(description)
    write_results('ceiling', 'What the gripper\'s joints cannot tell (real recordings)', [
        'Oracle linear fit of the ground truth on the analytical wrench, fitted on each '
        'recording itself (RMSE, N and N·m): no honest estimator does better with a linear '
        'correction.', '', *oracle_linear_fit(recordings, model), '',
        'The hybrid\'s training error: what it reaches on recordings it has seen (its held-out '
        'figures can be expected above it):', '',
        *training_error(recordings, description), '',
        'Under active compliance the arm moved; its motion (in the bag, not sensed by the '
        'gripper) explains much of what the ground truth adds to the gripper\'s estimate:', '',
        *explained_by_arm(recordings, model, paths),
    ])


if __name__ == '__main__':
    main()
