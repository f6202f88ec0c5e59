"""Grip regulation in the simulator: the fixed grasp against the grip controller.

1. Closed loop, one sample at a time, the nodes' own cores: the simulator (full realism)
   -> its joints -> the estimator's contact forces (force_estimator.contact) -> the
   regulator (grip_controller.regulator) -> the goal PWM -> the simulated servos' torque
   limit (the driver's sim backend calibration), acting on the next sample. On `pull_free`
   (15-25 N out of the grasp) and on guidance profiles (push_x, cross, circle), with the
   fixed grasp (goal PWM 0.28) and regulated: the forearm's largest displacement in the
   grasp (|x, z| of ground_truth/limb_pose), over the whole run and before the regulated
   grip first reaches the comfort bound; the grip force (the least finger squeeze: what
   every finger applies) and the largest finger squeeze against the comfort bound; the
   largest command. Plot: bench/results/grip.png.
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
from force_estimator.contact import ContactForces
from grip_controller.regulator import GripRegulator, GripTable
from gripper_driver.sim import GraspSimulator, Profile, Realism
from gripper_driver.sim_backend import SIM_TORQUE_PER_DUTY
from gripper_model.description import load_description

from .common import REPO, RESULTS, write_results

GRIPPER = load_description('taislab_4f_compliant')
FLOOR = 0.28
RATE = 100.0
DURATION = 12.0
RUNS = [('pull_free', 6), ('pull_free', 1), ('pull_free', 2), ('push_x', 1), ('cross', 4), ('circle', 5)]


def closed_loop(profile: str, seed: int, regulate: bool, duration=DURATION, wrench=None):
    """Per sample: displacement (n, 3), command (n, F), true squeeze (n, F), slipping (n,)."""
    sim = GraspSimulator(GRIPPER, profile, seed, Realism.full(), duration=duration, rate_hz=RATE)
    contacts = ContactForces(AnalyticalModel(GRIPPER))
    comfort = GRIPPER.comfort
    regulator = GripRegulator(GRIPPER.n_fingers, GripTable(), comfort, FLOOR)
    sim.set_grip_torque(SIM_TORQUE_PER_DUTY * regulator.command)
    out = dict(displacement=[], command=[], squeeze=[], slipping=[])
    for k in range(int(duration * RATE)):
        t = k / RATE
        s = sim.step(t, human_wrench=None if wrench is None else wrench(t))
        out['displacement'].append(s.limb_displacement)
        out['squeeze'].append(sim.last_evaluation.pad_force.sum(-1))
        out['slipping'].append(s.slipping)
        if regulate:
            sim.set_grip_torque(SIM_TORQUE_PER_DUTY * regulator.update(*contacts.step(s.joints)))
        out['command'].append(regulator.command.copy())
    return {key: np.array(value) for key, value in out.items()}


def compare(profile, seed):
    fixed, regulated = closed_loop(profile, seed, False), closed_loop(profile, seed, True)
    bound = GRIPPER.comfort
    reached = np.flatnonzero(regulated['command'].max(1) >= bound.max_grip_pwm - 1e-12)
    until = reached[0] if len(reached) else len(regulated['command'])
    size = lambda run, n=None: np.linalg.norm(run['displacement'][:n, :2], axis=1).max() * 1e3  # noqa: E731
    row = dict(
        profile=profile, seed=seed, peak=Profile(profile, DURATION, seed).sample(
            np.arange(0, DURATION, 1 / RATE))[:, :2].__abs__().max(0),
        fixed=size(fixed), regulated=size(regulated), until=until / RATE,
        fixed_until=size(fixed, until), regulated_until=size(regulated, until),
        grip_fixed=fixed['squeeze'].min(1).max(), grip_regulated=regulated['squeeze'].min(1).max(),
        finger_regulated=regulated['squeeze'].max(), command=regulated['command'].max(),
        slip_fixed=int(fixed['slipping'].sum()), slip_regulated=int(regulated['slipping'].sum()))
    return row, fixed, regulated


def plot(fixed, regulated, path):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    t = np.arange(len(fixed['command'])) / RATE
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    for run, label, style in ((fixed, 'fixed grasp', '--'), (regulated, 'grip controller', '-')):
        axes[0].plot(t, np.linalg.norm(run['displacement'][:, :2], axis=1) * 1e3, style, label=label)
        axes[1].plot(t, run['command'].max(1), style, label=label)
        axes[2].plot(t, run['squeeze'].min(1), style, label=label)
    axes[1].axhline(GRIPPER.comfort.max_grip_pwm, color='k', lw=0.8, label='comfort bound')
    axes[2].axhline(GRIPPER.comfort.max_finger_force, color='k', lw=0.8, label='comfort bound')
    axes[0].set_ylabel('forearm displacement [mm]')
    axes[1].set_ylabel('goal PWM [duty]')
    axes[2].set_ylabel('grip force [N]\n(least finger squeeze)')
    axes[2].set_xlabel('time [s]')
    axes[0].set_yscale('log')
    axes[0].set_title('pull_free, seed 6: the person pulls 16 N out of the grasp')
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
    from msg_conventions.ros import contract_qos, ns_to_stamp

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
    received = []
    pub = node.create_publisher(JointState, names.JOINT_STATES, contract_qos())
    node.create_subscription(JointState, names.GRIP_CMD,
                             lambda m: received.append((time.perf_counter(), list(m.effort))), contract_qos())
    enable = node.create_client(SetBool, 'grip_controller/enable')
    joint_names = list(names.joint_names(4))
    latencies = []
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
            published_at = None
            next_time = time.perf_counter()
            for k, sample in enumerate(joints):
                msg = JointState(name=joint_names, position=sample.reshape(-1).tolist())
                msg.header.stamp = ns_to_stamp(node.get_clock().now().nanoseconds)
                msg.header.frame_id = names.DEFAULT_FRAME
                pub.publish(msg)
                if k == step:
                    published_at = time.perf_counter()
                next_time += 1 / RATE
                while time.perf_counter() < next_time:
                    executor.spin_once(timeout_sec=max(0.0, next_time - time.perf_counter()))
                if published_at is not None and any(max(e) > FLOOR for _, e in received):
                    break
            adjusted = [t for t, e in received if max(e) > FLOOR]
            if published_at is not None and adjusted:
                latencies.append(adjusted[0] - published_at)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown()
        for proc in procs:
            proc.terminate()
            proc.wait(10)
    return np.array(latencies)


def main():
    rows, runs = [], {}
    for profile, seed in RUNS:
        row, fixed, regulated = compare(profile, seed)
        rows.append(row)
        runs[(profile, seed)] = (fixed, regulated)
        print(row, flush=True)
    plot(*runs[('pull_free', 6)], RESULTS / 'grip.png')
    joints, step = step_samples()
    samples = samples_to_adjust(joints, step)
    latency = reaction_over_topics(joints, step)
    bound = GRIPPER.comfort
    lines = [
        'Closed loop in the simulator (full realism, 12 s at 100 Hz, the nodes\' cores one sample',
        'at a time; the grip acts on the next sample). Displacement: the forearm\'s largest |x, z|',
        'in the grasp (ground_truth/limb_pose) [mm]; "until bound": before the regulated grip first',
        f'reaches the comfort bound (goal PWM {bound.max_grip_pwm}; the whole run if it never does).',
        f'Grip force: the least finger squeeze (true) [N], bound {bound.max_finger_force} N; finger: the',
        'largest single finger squeeze (the person pushing into a finger adds to it).', '',
        '| profile | seed | peak |Fx|, |Fz| [N] | displacement fixed / regulated | ratio | until bound [s] '
        '| fixed / regulated until bound | ratio | grip force fixed / regulated | finger max | '
        'command max | slipping samples fixed / regulated |',
        '|---|---|---|---|---|---|---|---|---|---|---|---|',
    ]
    for r in rows:
        lines.append(
            f"| {r['profile']} | {r['seed']} | {r['peak'][0]:.1f}, {r['peak'][1]:.1f} | "
            f"{r['fixed']:.2f} / {r['regulated']:.2f} | {r['regulated'] / r['fixed']:.2f} | "
            f"{r['until']:.2f} | {r['fixed_until']:.2f} / {r['regulated_until']:.2f} | "
            f"{r['regulated_until'] / max(r['fixed_until'], 1e-12):.2f} | "
            f"{r['grip_fixed']:.2f} / {r['grip_regulated']:.2f} | {r['finger_regulated']:.2f} | "
            f"{r['command']:.3f} | {r['slip_fixed']} / {r['slip_regulated']} |")
    lines += [
        '', 'Plot (pull_free, seed 6): `bench/results/grip.png`.', '',
        '## Reaction time: a step in load to the first grip adjustment',
        '',
        'A 15 N pull appears between two samples of a held grasp (simulated, full realism). The',
        f'estimate crosses a Table 1 band after {samples} sample(s) of the step (offline, the same',
        'cores). Over topics (force_estimator and grip_controller in their own processes, joint_states',
        f'played at 100 Hz, {len(latency)} steps): from publishing the first sample after the step to',
        f'receiving the first grip_cmd above the fixed grasp: median {np.median(latency) * 1e3:.1f} ms, '
        f'p90 {np.percentile(latency, 90) * 1e3:.1f} ms, max {latency.max() * 1e3:.1f} ms; '
        f'{int((latency > 0.070).sum())} of {len(latency)} above 70 ms.',
        'All: ' + ', '.join(f'{v * 1e3:.1f}' for v in latency) + ' ms.',
        'Add up to one sample period (10 ms at 100 Hz) for the step falling between two samples.',
        'Yardstick: people adjust their grip in about 70 ms.',
    ]
    write_results('grip', 'Grip regulation in the simulator: fixed grasp against the grip controller', lines)


if __name__ == '__main__':
    main()
