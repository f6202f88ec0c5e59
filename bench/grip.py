"""Grip regulation in the simulator: the fixed grasp against the grip controller.

1. Closed loop, one sample at a time, the nodes' own cores: the simulator (full realism)
   -> its joints -> the estimator's contact forces (force_estimator.contact_forces) -> the
   regulator (grip_controller.regulator) -> the goal PWM -> the simulated servos' torque
   limit (the driver's sim backend calibration), acting on the next sample. On `pull_free`
   (15-25 N out of the grasp) and on guidance profiles (push_x, cross, circle), with the
   fixed grasp (goal PWM 0.28) and regulated: the forearm's largest displacement in the
   grasp (|x, z| of ground_truth/limb_pose), over the whole run, until the regulated grip
   first reaches the comfort bound (the regulator can close no further) and until the load
   exceeds what the bound holds (a grasp held at the bound slides); whether the fixed grasp
   slides in each window (where it does not, there is nothing to halve); the grip force
   (the least finger squeeze: what every finger applies, true and as estimated) against
   the comfort bound, the samples above it and whether they follow a re-seat of the
   forearm by the simulator; the estimate's error near the bound (the regulator's
   force_margin); the largest command. Plots: bench/results/grip.png, grip_pull_free_2.png.
2. Reaction time over topics: force_estimator and grip_controller nodes in their own
   processes; this process plays a simulated step in load (a 15 N pull, at once) as
   joint_states at 100 Hz in real time and receives grip_cmd. Reaction = the first grip
   adjustment received - the first joint_states sample after the step published; plus the
   samples the estimate needed to cross a band. The grip-control paper's yardstick: people
   react in 70 ms; its 750 ms loop was too slow.
"""
import os
import subprocess
import sys
import time

import numpy as np

from force_estimator.analytical import AnalyticalModel
from force_estimator.contact_forces import ContactForces
from force_estimator.limb_pose import LimbPose
from grip_controller.regulator import GripRegulator, GripTable
from gripper_driver.sim import GraspSimulator, Profile, Realism, SimulationError
from gripper_driver.sim.simulator import PASSIVE_FRICTION
from gripper_driver.sim_backend import SIM_TORQUE_PER_DUTY
from gripper_model.description import load_description

from .common import REPO, RESULTS, write_results

GRIPPER = load_description('taislab_4f_compliant')
FLOOR = 0.28
RATE = 100.0
DURATION = 12.0
# Seeds 0-10 of the pull out of the grasp, 0-4 of each guidance profile (0 is the driver's
# default sim_seed): every seed run, none picked (seed 6 is the plot, as before).
RUNS = [('pull_free', seed) for seed in range(0, 11)] + [
    (profile, seed) for profile in ('push_x', 'cross', 'circle') for seed in range(0, 5)]


def closed_loop(profile: str, seed: int, regulate: bool, duration=DURATION, wrench=None, fixed_at=FLOOR):
    """Per sample: displacement (n, 3), command (n, F), true squeeze (n, F), slipping (n,);
    `freed`: the time the forearm left the grasp (the simulator finds no equilibrium even
    without the person's wrench: pulled free), else None. Unregulated, the grip stays at
    `fixed_at`."""
    sim = GraspSimulator(GRIPPER, profile, seed, Realism.full(), duration=duration, rate_hz=RATE)
    contacts = ContactForces(AnalyticalModel(GRIPPER))
    comfort = GRIPPER.comfort
    regulator = GripRegulator(GRIPPER.n_fingers, GripTable(), comfort, FLOOR)
    regulator.command[:] = fixed_at
    sim.set_grip_torque(SIM_TORQUE_PER_DUTY * regulator.command)
    out = dict(displacement=[], command=[], squeeze=[], estimated=[], slipping=[], reseated=[], at_bound=[],
               slid=[], joints=[], true_wrench=[], shear_moment=[])
    freed = None
    anchors, slid = None, np.zeros((GRIPPER.n_fingers, 2))
    limit = regulator.table.force_limit(comfort)
    for k in range(int(duration * RATE)):
        t = k / RATE
        person = sim.profile.sample(np.array(t)) if wrench is None else np.asarray(wrench(t), float)
        try:
            s = sim.step(t, human_wrench=None if wrench is None else person)
        except SimulationError:
            freed = t
            break
        out['displacement'].append(s.limb_displacement)
        out['squeeze'].append(sim.last_evaluation.pad_force.sum(-1))
        # What the joints can show of the load, beside the truth (before_slide); a pad's shear
        # acts on its joint with w/2 of moment arm.
        out['joints'].append(s.joints)
        out['true_wrench'].append(s.true_wrench)
        out['shear_moment'].append(np.abs(sim.last_evaluation.pad_tangential).max() * GRIPPER.geometry.w / 2)
        out['slipping'].append(s.slipping)
        out['reseated'].append(reseated(sim, s, person))
        # How far each pad slid on the skin: its skin anchor's moves while it slides (a
        # re-seat's jump is not a slide)
        if anchors is not None and sim.pad_anchors is not None and not out['reseated'][-1]:
            slid += np.where(s.pads_sliding, np.linalg.norm(sim.pad_anchors - anchors, axis=-1), 0.0)
        anchors = None if sim.pad_anchors is None else sim.pad_anchors.copy()
        out['slid'].append(slid.max())
        estimate = contacts.step(s.joints)
        out['estimated'].append(estimate[2])
        if regulate:
            sim.set_grip_torque(SIM_TORQUE_PER_DUTY * regulator.update(*estimate))
        out['command'].append(regulator.command.copy())
        # The regulator can close no further: at the goal PWM bound or its grip force limit.
        out['at_bound'].append(regulate and (regulator.command.max() >= comfort.max_grip_pwm - 1e-12
                                             or estimate[2].min() >= limit))
    result = {key: np.array(value) for key, value in out.items()}
    result['freed'] = freed
    return result


def reseated(sim, sample, person) -> bool:
    """The simulator's old fallback for a pull beyond what the grasp holds (no wrench at all:
    the forearm sprang back into the grasp and the next sample applied the whole pull to it
    again), which it no longer has: a sample `slipping` with next to nothing reaching the
    gripper under a pull. Kept as a check that none happens."""
    pull = np.linalg.norm(person[:2])
    return bool(sim.slipping and pull > 5.0 and np.linalg.norm(sample.true_wrench[:2]) < 0.1 * pull)


def over_bound(run, bound, after=5):
    """(samples with the true grip force past the bound, of them in a stretch that starts
    within `after` samples of a re-seat, the smallest command on them)."""
    over = run['squeeze'].min(1) > bound
    if not over.any():
        return 0, 0, np.nan
    starts = np.flatnonzero(over & ~np.r_[False, over[:-1]])
    ends = np.flatnonzero(over & ~np.r_[over[1:], False]) + 1
    seats = np.flatnonzero(run['reseated'])
    following = sum(e - b for b, e in zip(starts, ends) if ((seats <= b) & (seats >= b - after)).any())
    return int(over.sum()), int(following), float(run['command'].max(1)[over].min())


def compare(profile, seed):
    """The fixed grasp, the regulated one and a grasp held at the comfort bound throughout
    (the most any grip within the bound holds) on one profile.

    Two windows for "until the comfort bound is reached": until the regulated command first
    reaches the bound (`until`), and until the load exceeds what the bound holds, the held-at-
    bound grasp's first sliding sample (`holdable`; simulator truth, whatever the controller
    does). A regulator that reaches the bound later looks better on the first; the second is
    the same for any regulator. The must-hold applies where the fixed grasp slides in it."""
    bound = GRIPPER.comfort
    fixed, regulated = closed_loop(profile, seed, False), closed_loop(profile, seed, True)
    at_bound = closed_loop(profile, seed, False, fixed_at=bound.max_grip_pwm)
    acted = np.flatnonzero((regulated['command'] != FLOOR).any(1))
    reached = np.flatnonzero(regulated['at_bound'])
    until = reached[0] if len(reached) else len(regulated['command'])
    slides = np.flatnonzero(at_bound['slipping'])
    holdable = min(slides[0] if len(slides) else len(at_bound['slipping']), len(fixed['slipping']),
                   len(regulated['slipping']))
    size = lambda run, n=None: np.linalg.norm(run['displacement'][:n, :2], axis=1).max() * 1e3  # noqa: E731
    first_slide = np.flatnonzero(fixed['slipping'])
    grip = lambda run: run['squeeze'].min(1)  # noqa: E731
    over_fixed, seated_fixed, _ = over_bound(fixed, bound.max_finger_force)
    over_regulated, seated_regulated, command_over = over_bound(regulated, bound.max_finger_force)
    row = dict(
        profile=profile, seed=seed, peak=Profile(profile, DURATION, seed).sample(
            np.arange(0, DURATION, 1 / RATE))[:, :2].__abs__().max(0),
        fixed=size(fixed), regulated=size(regulated), until=until / RATE,
        acts=acted[0] / RATE if len(acted) else None,
        # Both runs are the same up to the regulator's first command: how far the forearm had
        # gone by then, and by the fixed grasp's first sliding sample.
        moved_acts=displacement_mm(fixed, acted[0]) if len(acted) and acted[0] < len(fixed['displacement']) else None,
        first_slide=first_slide[0] / RATE if len(first_slide) else None,
        moved_first_slide=displacement_mm(fixed, first_slide[0]) if len(first_slide) else None,
        grip_moved_until=grip_moved(fixed, regulated, until),
        grip_moved_holdable=grip_moved(fixed, regulated, holdable),
        **after_bound(regulated, at_bound, until, holdable),
        fixed_until=size(fixed, until), regulated_until=size(regulated, until),
        holdable=holdable / RATE, fixed_holdable=size(fixed, holdable), regulated_holdable=size(regulated, holdable),
        # The most any grip within the bound holds: the grasp at the bound from the start.
        held_until=size(at_bound, until), held_holdable=size(at_bound, holdable),
        **before_slide(fixed, first_slide),
        fixed_slides=int(fixed['slipping'][:holdable].sum()),
        fixed_slides_until=int(fixed['slipping'][:until].sum()),
        grip_fixed=grip(fixed).max(), grip_regulated=grip(regulated).max(),
        over_fixed=over_fixed, over_regulated=over_regulated, seated_fixed=seated_fixed,
        seated_regulated=seated_regulated, command_over=command_over,
        reseats_fixed=int(fixed['reseated'].sum()), reseats_regulated=int(regulated['reseated'].sum()),
        finger_regulated=regulated['squeeze'].max(), command=regulated['command'].max(),
        slip_fixed=int(fixed['slipping'].sum()), slip_regulated=int(regulated['slipping'].sum()),
        slid_fixed=fixed['slid'][-1] * 1e3, slid_regulated=regulated['slid'][-1] * 1e3,
        slid_fixed_until=fixed['slid'][:until][-1] * 1e3 if until else 0.0,
        slid_regulated_until=regulated['slid'][:until][-1] * 1e3 if until else 0.0,
        freed_fixed=fixed['freed'], freed_regulated=regulated['freed'])
    return row, fixed, regulated, at_bound


def before_slide(fixed, first_slide, reference=10):
    """What the joints show of the load on the fixed grasp's last sample before its first slide:
    the person's pull through the grasp (true |Fx, Fz| [N]) against the change of the
    analytical wrench from its grasp (the first `reference` samples, as the estimator tares),
    the largest pad shear's moment at its joint [mN·m] against the passive joints' Coulomb
    friction, and the forearm's displacement, true and estimated from the joints [mm]."""
    if not len(first_slide) or first_slide[0] <= reference:
        return dict(pull=None)
    k = first_slide[0] - 1
    model = AnalyticalModel(GRIPPER)
    wrench = model.wrench(fixed['joints'][:k + 1])
    change = wrench[k, :2] - wrench[:reference, :2].mean(0)
    seen = LimbPose(model, reference).batch(fixed['joints'][:k + 1])[k]
    return dict(pull=float(np.linalg.norm(fixed['true_wrench'][k, :2])), seen=float(np.linalg.norm(change)),
                shear_moment=float(fixed['shear_moment'][k] * 1e3), moved_true=displacement_mm(fixed, k),
                moved_seen=float(np.linalg.norm(seen[:2]) * 1e3))


def displacement_mm(run, k) -> float:
    """The forearm's displacement |x, z| in the grasp at sample k [mm]."""
    return float(np.linalg.norm(run['displacement'][k, :2]) * 1e3)


def after_bound(regulated, at_bound, until, holdable):
    """From the regulated grip's first reaching the bound to the holdable window's end: how far
    its command fell back (the grip given back under the load) and its true grip force
    against the grasp held at the bound from the start, over those samples (medians)."""
    end = min(holdable, len(regulated['command']), len(at_bound['squeeze']))
    if until >= end:
        return dict(given_back=0.0, grip_after=None, grip_held=None)
    command = regulated['command'][until:end].max(1)
    return dict(given_back=float(command[0] - command.min()),
                grip_after=float(np.median(regulated['squeeze'][until:end].min(1))),
                grip_held=float(np.median(at_bound['squeeze'][until:end].min(1))))


def grip_moved(fixed, regulated, n):
    """How much further the regulated forearm is than the fixed one [mm] (largest over the first
    n samples) on samples where neither grasp slides: the grip's own motion, not a slip."""
    n = min(n, len(fixed['slipping']), len(regulated['slipping']))
    still = ~fixed['slipping'][:n] & ~regulated['slipping'][:n]
    if not still.any():
        return 0.0
    norm = lambda run: np.linalg.norm(run['displacement'][:n, :2], axis=1)[still] * 1e3  # noqa: E731
    return float(max((norm(regulated) - norm(fixed)).max(), 0.0))


def plot(fixed, regulated, path, title):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    for run, label, style in ((fixed, 'fixed grasp', '--'), (regulated, 'grip controller', '-')):
        t = np.arange(len(run['command'])) / RATE
        axes[0].plot(t, np.linalg.norm(run['displacement'][:, :2], axis=1) * 1e3, style, label=label)
        axes[1].plot(t, run['command'].max(1), style, label=label)
        axes[2].plot(t, run['squeeze'].min(1), style, label=label)
    axes[1].axhline(GRIPPER.comfort.max_grip_pwm, color='k', lw=0.8, label='comfort bound')
    axes[2].axhline(GRIPPER.comfort.max_finger_force, color='k', lw=0.8, label='comfort bound')
    axes[2].plot(np.arange(len(regulated['estimated'])) / RATE, regulated['estimated'].min(1), ':', lw=0.8,
                 label='grip controller, as estimated')
    axes[0].set_ylabel('forearm displacement [mm]')
    axes[1].set_ylabel('goal PWM [duty]')
    axes[2].set_ylabel('grip force [N]\n(least finger squeeze)')
    axes[2].set_xlabel('time [s]')
    axes[0].set_yscale('log')
    axes[0].set_title(title, fontsize=9)
    for ax in axes:
        ax.legend(loc='upper left', fontsize=8)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


# ------------------------------------------------------------------ reaction time
STEP_AT = 2.0      # s into the run
STEP_PULL = np.array([0.0, 15.0, 0.0])


def step_samples():
    """joint_states of a fixed grasp with a 15 N pull appearing at STEP_AT (from one sample
    to the next), and the first sample index after the step."""
    sim = GraspSimulator(GRIPPER, 'hold', 3, Realism.full(), duration=4.0, rate_hz=RATE)
    joints = [sim.step(k / RATE, human_wrench=STEP_PULL * (k / RATE >= STEP_AT)).joints
              for k in range(int(3.0 * RATE))]
    return np.array(joints), int(STEP_AT * RATE)


def samples_to_adjust(joints, step):
    contacts = ContactForces(AnalyticalModel(GRIPPER))
    regulator = GripRegulator(4, GripTable(), GRIPPER.comfort, FLOOR)
    for k, sample in enumerate(joints):
        command = regulator.update(*contacts.step(sample))
        if k >= step and command.max() > FLOOR:
            return k - step
    return None


def reaction_over_topics(joints, step, repeats=20):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState
    from std_srvs.srv import SetBool

    from msg_conventions import names
    from msg_conventions.ros import contract_qos, ns_to_stamp, stamp_to_ns

    env = dict(os.environ, PYTHONPATH=str(REPO), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    env.setdefault('ROS_DOMAIN_ID', str(150 + os.getpid() % 50))
    os.environ.update({k: env[k] for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE')})
    procs = [subprocess.Popen([sys.executable, '-m', module, '--ros-args', '-r', '__ns:=/gripper'],
                              cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
             for module in ('force_estimator.node', 'grip_controller.node')]
    rclpy.init()
    node = rclpy.create_node('bench_grip', namespace='/gripper')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    received, contacts = [], {}
    pub = node.create_publisher(JointState, names.JOINT_STATES, contract_qos())
    node.create_subscription(JointState, names.GRIP_CMD, lambda m: received.append(
        (time.perf_counter(), list(m.effort), stamp_to_ns(m.header.stamp))), contract_qos())
    node.create_subscription(JointState, names.CONTACT_FORCES, lambda m: contacts.setdefault(
        stamp_to_ns(m.header.stamp), time.perf_counter()), contract_qos())
    enable = node.create_client(SetBool, 'grip_controller/enable')
    joint_names = list(names.joint_names(4))
    latencies, legs = [], []
    try:
        deadline = time.monotonic() + 30
        while (pub.get_subscription_count() == 0 or node.count_publishers(names.GRIP_CMD) == 0
               or not enable.service_is_ready()) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        for _ in range(repeats):
            for on in (False, True):       # a fresh start from the fixed grasp each time
                future = enable.call_async(SetBool.Request(data=on))
                executor.spin_until_future_complete(future, timeout_sec=5)
            start = time.perf_counter()
            while time.perf_counter() - start < 0.2:
                executor.spin_once(timeout_sec=0.01)
            received.clear()
            contacts.clear()
            published_at = None
            next_time = time.perf_counter()
            for k, sample in enumerate(joints):
                msg = JointState(name=joint_names, position=sample.reshape(-1).tolist())
                msg.header.stamp = ns_to_stamp(node.get_clock().now().nanoseconds)
                msg.header.frame_id = names.DEFAULT_FRAME
                pub.publish(msg)
                if k == step:
                    published_at, step_stamp = time.perf_counter(), stamp_to_ns(msg.header.stamp)
                next_time += 1 / RATE
                while time.perf_counter() < next_time:
                    executor.spin_once(timeout_sec=max(0.0, next_time - time.perf_counter()))
                if published_at is not None and any(max(e) > FLOOR for _, e, _ in received):
                    break
            adjusted = [(t, stamp) for t, e, stamp in received if max(e) > FLOOR]
            if published_at is not None and adjusted:
                latencies.append(adjusted[0][0] - published_at)
                # Where the time went: publish -> the estimator's contact_forces of the sample
                # the controller acted on (received here) -> its grip_cmd (received here).
                acted_on = contacts.get(adjusted[0][1])
                legs.append((np.nan, np.nan) if acted_on is None else
                            (acted_on - published_at - (adjusted[0][1] - step_stamp) * 1e-9,
                             adjusted[0][0] - acted_on))
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown()
        for proc in procs:
            proc.terminate()
            proc.wait(10)
    return np.array(latencies), np.array(legs).reshape(-1, 2)


def freed(value) -> str:
    return '' if value is None else f' (free at {value:.2f} s)'


WINDOWS = (
    # name, window length key, fixed / regulated / held-at-bound displacement keys, the fixed
    # grasp's sliding samples in it
    ('until the comfort bound is reached', 'until', 'fixed_until', 'regulated_until', 'held_until',
     'fixed_slides_until'),
    ('until the load exceeds what the bound holds', 'holdable', 'fixed_holdable', 'regulated_holdable',
     'held_holdable', 'fixed_slides'),
)


def ratio_cell(r, fixed_key, regulated_key, slides_key) -> str:
    if r[slides_key] == 0:
        return 'fixed holds: nothing to halve'
    return f"{r[regulated_key] / max(r[fixed_key], 1e-12):.2f}"


def must_hold(rows) -> list[str]:
    """The must-hold per window, over the runs where the fixed grasp slides in it."""
    out = []
    for name, _, fixed_key, regulated_key, held_key, slides_key in WINDOWS:
        applies = [r for r in rows if r[slides_key] > 0]
        held = [r for r in applies if r[regulated_key] <= 0.5 * r[fixed_key]]
        failed = [r for r in applies if r not in held]
        beyond = [r for r in failed if r[held_key] > 0.5 * r[fixed_key]]
        spare = [r for r in rows if r[slides_key] == 0]
        out.append(f'- {name}: at most half on {len(held)} of the {len(applies)} runs where the fixed grasp '
                   f'slides in the window ({", ".join(run_ratio(r, fixed_key, regulated_key) for r in held)}); '
                   f'not on {"; ".join(failed_ratio(r, fixed_key, regulated_key) for r in failed) or "none"}. '
                   f'Of those, no grip within the bound halves {len(beyond)}: the grasp held at the bound from '
                   f'the start displaces more than half the fixed one\'s '
                   f'({", ".join(run_ratio(r, fixed_key, held_key) for r in beyond) or "none"}). '
                   f'The fixed grasp does not slide in it on the other {len(spare)}: nothing to halve.')
    return out


def joints_before_slide(rows) -> list[str]:
    """What the joints showed of the pull just before the fixed grasp's first slide."""
    out = []
    for r in rows:
        if r['profile'] != 'pull_free' or r['pull'] is None:
            continue
        out.append(f"| {r['seed']} | {r['first_slide']:.2f} | {r['pull']:.1f} | {r['seen']:.2f} | "
                   f"{r['shear_moment']:.1f} | {r['moved_true']:.2f} / {r['moved_seen']:.2f} |")
    return out


def run_ratio(r, fixed_key, regulated_key) -> str:
    return f"{r['profile']} {r['seed']}: {r[regulated_key] / max(r[fixed_key], 1e-12):.2f}"


def why_not(r, fixed_key, regulated_key) -> str:
    """A run not halved: what the displacement already was when the grip could first act, or
    the grip's own motion where the regulated forearm went further than the fixed one."""
    half = 0.5 * r[fixed_key]
    moved = r['grip_moved_until' if fixed_key == 'fixed_until' else 'grip_moved_holdable']
    if r[regulated_key] > r[fixed_key] and moved > 0:
        return (f"the regulated forearm {moved:.2f} mm further than the fixed one on samples where neither "
                f"grasp slides: closing the grip moves it")
    if r['moved_first_slide'] is not None and r['moved_first_slide'] > half:
        return (f"{r['moved_first_slide']:.2f} mm already at the fixed grasp's first slide, the give before "
                f"any slide, more than half its {r[fixed_key]:.2f}")
    if r['acts'] is not None and r['first_slide'] is not None and r['acts'] > r['first_slide']:
        return (f"the regulator first acts {round((r['acts'] - r['first_slide']) * RATE)} samples after the "
                f"fixed grasp's first slide, {r['moved_acts']:.2f} mm then ({r['moved_first_slide']:.2f} mm at "
                f"the slide, half its {r[fixed_key]:.2f} is {half:.2f}): the estimate shows the slide late")
    if r['moved_acts'] is not None and r['moved_acts'] > half:
        return (f"{r['moved_acts']:.2f} mm already when the regulator first acts, more than half the fixed "
                f"grasp's {r[fixed_key]:.2f}")
    return None


def failed_ratio(r, fixed_key, regulated_key) -> str:
    why = why_not(r, fixed_key, regulated_key)
    if why is None:   # the grip acted in time and the forearm still went on
        why = (f"{r['moved_acts']:.2f} mm when the regulator first acts, at {r['acts']:.2f} s, the bound reached at "
               f"{r['until']:.2f} s, and the regulated forearm went on to {r[regulated_key]:.2f} mm")
        if r['grip_after'] is not None:
            why += (f"; from the bound to the window's end the command fell back by {r['given_back']:.3f} and the "
                    f"true grip force was {r['grip_after']:.2f} N (median) against {r['grip_held']:.2f} N of the "
                    f"grasp held at the bound from the start")
    return f"{run_ratio(r, fixed_key, regulated_key)} ({why})"


def estimate_error(runs, low=9.0, high=11.0):
    """The grip force estimate against the simulator's truth (least finger squeeze of each),
    over every closed-loop sample with the estimate within [low, high] N (near the bound):
    (samples, median, p99 and largest true / estimate)."""
    true = np.concatenate([run['squeeze'].min(1) for run in runs])
    estimated = np.concatenate([run['estimated'].min(1) for run in runs])
    near = (estimated >= low) & (estimated <= high)
    q = true[near] / estimated[near]
    return int(near.sum()), float(np.median(q)), float(np.percentile(q, 99)), float(q.max())


def main():
    rows, runs = [], {}
    for profile, seed in RUNS:
        row, fixed, regulated, at_bound = compare(profile, seed)
        rows.append(row)
        runs[(profile, seed)] = (fixed, regulated, at_bound)
        print({k: v for k, v in row.items() if k != 'peak'}, flush=True)
    plot(*runs[('pull_free', 6)][:2], RESULTS / 'grip.png', 'pull_free, seed 6: the person pulls 16 N out of the grasp')
    plot(*runs[('pull_free', 2)][:2], RESULTS / 'grip_pull_free_2.png',
         'pull_free, seed 2: 22 N out of the grasp, beyond the bound: the forearm is pulled out of both')
    error = estimate_error([run for trio in runs.values() for run in trio])
    joints, step = step_samples()
    samples = samples_to_adjust(joints, step)
    latency, legs = reaction_over_topics(joints, step)
    bound = GRIPPER.comfort
    limit = GripTable().force_limit(bound)
    load = os.getloadavg()
    lines = [
        'Closed loop in the simulator (full realism, 12 s at 100 Hz, the nodes\' cores one sample',
        'at a time; the grip acts on the next sample). Displacement: the forearm\'s largest |x, z|',
        'in the grasp (ground_truth/limb_pose: its pose against the rest grasp at the start) [mm].',
        '',
        'Windows. "Until the bound": until the regulated grip first reaches the comfort bound, the',
        'first sample at which the regulator can close no further (its command at the goal PWM bound',
        f'{bound.max_grip_pwm}, or its estimated grip force at the force limit {limit:.2f} N); the whole run',
        'if it never does. "Holdable": until the load exceeds what the bound holds, the first',
        'sliding sample of a grasp held at the goal PWM bound throughout (simulator truth, the same',
        'for any controller). In each window the must-hold asks for something only where the fixed',
        'grasp slides in it: where it does not, its displacement is the fingers\' and the soft',
        'tissue\'s give under the load, which no grip halves ("fixed holds: nothing to halve").',
        '"Regulator acts": its first command off the fixed grasp; until then the two runs are the',
        'same, sample for sample (one simulator, one seed), and the grip acts from the next sample.',
        '"Displacement then": the forearm\'s displacement at the regulator\'s first command and at the',
        'fixed grasp\'s first sliding sample: where it is already more than half the fixed grasp\'s',
        'largest in the window, no grip acting from then on halves the window\'s largest. "Grip',
        'moves it": the largest excess of the regulated displacement over the fixed one on samples',
        'where neither grasp slides, until the bound / holdable. "Held at bound": the grasp held at',
        'the goal PWM bound from the start, the most any grip within the bound holds: where it',
        'displaces more than half the fixed grasp\'s largest in the window, no grip within the bound',
        'halves it, regulated or not.',
        '',
        f'Grip force: the least finger squeeze (true) [N], bound {bound.max_finger_force} N; the samples',
        'above it, and of them those in a stretch that starts within 5 samples of a re-seat (the',
        'simulator\'s old fallback for a pull beyond what the grasp holds: no wrench at all, the',
        'forearm put back into the grasp; the simulator now slides it on along the pull until it',
        'leaves the grasp, docs/simulator.md, so none is expected; the column checks it). "Command',
        'on them": the smallest regulated command on the samples above the bound. "free at": the',
        'forearm left the grasp (it slid out past the fingers: the run ends there). "Slid on the',
        'skin": how far the pad that slid most moved over the skin (its skin anchor\'s moves, a',
        're-seat\'s jump left out), beside the displacement, which also holds the grasp\'s give.', '',
        '| profile | seed | peak |Fx|, |Fz| [N] | displacement fixed / regulated | regulator acts [s] '
        '| fixed first slides [s] | displacement then: when it acts / fixed first slides '
        '| grip moves it, until bound / holdable [mm] '
        '| until bound [s] '
        '| fixed slides in it | fixed / regulated / held at bound | ratio | holdable [s] | fixed slides in it '
        '| fixed / regulated / held at bound | ratio | grip force max fixed / regulated '
        '| samples > bound fixed / regulated (after a re-seat) | command on them '
        '| re-seats fixed / regulated | command max '
        '| slipping samples fixed / regulated | slid on the skin fixed / regulated, until bound / whole run [mm] |',
        '|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|',
    ]
    for r in rows:
        lines.append(
            f"| {r['profile']} | {r['seed']} | {r['peak'][0]:.1f}, {r['peak'][1]:.1f} | "
            f"{r['fixed']:.2f}{freed(r['freed_fixed'])} / {r['regulated']:.2f}{freed(r['freed_regulated'])} | "
            + ('never' if r['acts'] is None else f"{r['acts']:.2f}") + ' | ' +
            ('never' if r['first_slide'] is None else f"{r['first_slide']:.2f}") + ' | ' +
            ('' if r['moved_acts'] is None else f"{r['moved_acts']:.2f}") + ' / ' +
            ('' if r['moved_first_slide'] is None else f"{r['moved_first_slide']:.2f}") + ' | ' +
            f"{r['grip_moved_until']:.2f} / {r['grip_moved_holdable']:.2f} | " +
            f"{r['until']:.2f} | {r['fixed_slides_until']} | {r['fixed_until']:.2f} / {r['regulated_until']:.2f} / "
            f"{r['held_until']:.2f} | "
            f"{ratio_cell(r, 'fixed_until', 'regulated_until', 'fixed_slides_until')} | "
            f"{r['holdable']:.2f} | {r['fixed_slides']} | {r['fixed_holdable']:.2f} / {r['regulated_holdable']:.2f} / "
            f"{r['held_holdable']:.2f} | "
            f"{ratio_cell(r, 'fixed_holdable', 'regulated_holdable', 'fixed_slides')} | "
            f"{r['grip_fixed']:.2f} / {r['grip_regulated']:.2f} | "
            f"{r['over_fixed']} ({r['seated_fixed']}) / {r['over_regulated']} ({r['seated_regulated']}) | "
            + ('' if np.isnan(r['command_over']) else f"{r['command_over']:.3f}") +
            f" | {r['reseats_fixed']} / {r['reseats_regulated']} | {r['command']:.3f} | "
            f"{r['slip_fixed']} / {r['slip_regulated']} | "
            f"{r['slid_fixed_until']:.2f} / {r['slid_regulated_until']:.2f}, "
            f"{r['slid_fixed']:.2f} / {r['slid_regulated']:.2f} |")
    over = sum(r['over_regulated'] for r in rows)
    seated = sum(r['seated_regulated'] for r in rows)
    lines += [
        '', 'With regulation the largest displacement at most half of the fixed grasp\'s:', '',
        *must_hold(rows),
        '', 'What the joints show of the pull before the fixed grasp first slides (`pull_free`, its last',
        'sample before the slide): the person\'s pull through the grasp (true), the change of the',
        'analytical wrench from the grasp (what the joints show of it), the largest pad shear\'s moment',
        f'at its joint (its moment arm w/2; the passive joints\' Coulomb friction is '
        f'{PASSIVE_FRICTION.torque * 1e3:.0f} mN·m), and the',
        'forearm\'s displacement, true and as the estimator\'s limb pose reads it from the joints:', '',
        '| seed | fixed first slides [s] | pull [N] | wrench change seen [N] | largest pad shear at its joint '
        '[mN·m] | displacement true / from the joints [mm] |',
        '|---|---|---|---|---|---|',
        *joints_before_slide(rows),
        '', 'The grip force never above the bound:', '',
        f'- the command never exceeds the goal PWM bound: largest {max(r["command"] for r in rows):.3f} '
        f'(bound {bound.max_grip_pwm}).',
        f'- the regulated grip force exceeds {bound.max_finger_force} N on {over} samples in all, on '
        f'{sum(r["over_regulated"] > 0 for r in rows)} of the {len(rows)} runs; {seated} of them in a '
        f'stretch that starts within 5 samples of a re-seat (the fixed grasp: '
        f'{sum(r["over_fixed"] for r in rows)}, {sum(r["seated_fixed"] for r in rows)}).',
        f'- the estimate near the bound: over the {error[0]} closed-loop samples (fixed, regulated and '
        f'held at the bound, every run) with the estimated grip force within 9-11 N, true / estimated '
        f'median {error[1]:.2f}, p99 {error[2]:.2f}, largest {error[3]:.2f}: a force_margin of '
        f'{max(error[3] - 1, 0):.3f} covers it (the regulator\'s is {GripTable().force_margin}).',
        '', 'Plots: `bench/results/grip.png` (pull_free, seed 6), `bench/results/grip_pull_free_2.png`.', '',
        '## Reaction time: a step in load to the first grip adjustment',
        '',
        'A 15 N pull appears between two samples of a held grasp (simulated, full realism). The',
        f'estimate crosses a Table 1 band after {samples} sample(s) of the step (offline, the same',
        'cores). Over topics (force_estimator and grip_controller in their own processes, joint_states',
        f'played at 100 Hz, {len(latency)} steps, load average {load[0]:.1f} / {load[1]:.1f} over 1 / 5 min): '
        'from publishing the first sample after the step to',
        f'receiving the first grip_cmd above the fixed grasp: median {np.median(latency) * 1e3:.1f} ms, '
        f'p90 {np.percentile(latency, 90) * 1e3:.1f} ms, max {latency.max() * 1e3:.1f} ms; '
        f'{int((latency > 0.070).sum())} of {len(latency)} above 70 ms.',
        'All: ' + ', '.join(f'{v * 1e3:.1f}' for v in latency) + ' ms.',
    ]
    finite = legs[np.isfinite(legs).all(axis=1)]
    lines += [
        'Where the time goes (median / max): joint_states published -> its contact_forces received '
        f'here {np.median(finite[:, 0]) * 1e3:.1f} / {finite[:, 0].max() * 1e3:.1f} ms (the estimator '
        f'and one DDS hop); contact_forces -> grip_cmd received {np.median(finite[:, 1]) * 1e3:.1f} / '
        f'{finite[:, 1].max() * 1e3:.1f} ms (the grip controller and one hop); the rest is the samples the '
        'estimate needed.' if len(finite) else 'Where the time goes: no contact_forces matched.',
        'Add up to one sample period (10 ms at 100 Hz) for the step falling between two samples.',
        'Yardstick: people adjust their grip in about 70 ms.',
    ]
    write_results('grip', 'Grip regulation in the simulator: fixed grasp against the grip controller', lines)


if __name__ == '__main__':
    main()
