"""bench.arm_sim: the simulated Panda's own lag, and how fast it runs, alone and with the chain.

1. The arm's lag, lock-step (no ROS): a twist along gripper_link's X at Franka's ready pose,
   (a) a step of 0.05 m/s: when the commanded motion (the Servo's joint command through the
   Jacobian, ramping at the acceleration limit) and the arm's actual motion pass 50 % and
   90 % of it; (b) sines of 0.05 m/s at 0.5, 1, 3 Hz (the loop's phase crossover at the
   envelope's corner is near 3 Hz, docs/stability.md): the delay of the actual motion behind
   the twist, from the phase of a least-squares fit.
2. The core's speed, lock-step: simulated seconds per CPU second (the guide task, the arm
   following a moving twist).
3. The node, alone and with the chain (driver on the grasp simulator with the person's
   wrench, estimator, controller, as `make demo` runs them): its real-time factor and the
   CPU a simulated second costs, from its /diagnostics, after the 14 s guide task.
"""
import math
import os
import subprocess
import sys
import time

import numpy as np

from bench.common import write_timed_results

STEP, AMPLITUDE, FREQUENCIES = 0.05, 0.05, (0.5, 1.0, 3.0)


def _arm(**kw):
    from arm_sim.arm import ArmSim
    from gripper_model.description import load_description
    mount = load_description('taislab_4f_compliant').mount
    return ArmSim(mount.flange_z, mount.palm_z, **kw)


def _along_x(arm, x0) -> tuple[float, float]:
    """(commanded, actual) velocity of gripper_link along the start's X [m/s]."""
    commanded = (arm.jacobian_at(arm.data.qpos) @ arm.servo.command)[:3] @ x0
    return float(commanded), float(arm.velocity()[0] @ x0)


def step_response():
    arm = _arm()
    x0 = arm.pose().rotation[:, 0]
    rows = []
    for k in range(400):                         # 0.4 s at 1 ms
        arm.command([STEP, 0, 0, 0, 0, 0], 'gripper_link')
        arm.advance(0.001)
        rows.append((arm.time, *_along_x(arm, x0)))
    h = np.array(rows)

    def crossing(column, fraction):
        return float(h[np.argmax(h[:, column] >= fraction * STEP), 0])
    return {f: (crossing(1, f), crossing(2, f)) for f in (0.5, 0.9)}, float(h[:, 2].max() / STEP - 1)


def sine_delay(frequency: float) -> float:
    """The actual motion's delay behind the twist [s] at `frequency`, from the fitted phase."""
    arm = _arm()
    x0 = arm.pose().rotation[:, 0]
    w = 2 * math.pi * frequency
    rows = []
    for k in range(int(round((3 + 3 / frequency) / 0.001))):
        t = k * 0.001
        arm.command([AMPLITUDE * math.sin(w * t), 0, 0, 0, 0, 0], 'gripper_link')
        arm.advance(0.001)
        rows.append((t, _along_x(arm, x0)[1]))
    h = np.array(rows)
    late = h[:, 0] >= 3.0                        # settled (3 s)
    t, v = h[late, 0], h[late, 1]
    basis = np.column_stack([np.sin(w * t), np.cos(w * t)])
    (a, b), *_ = np.linalg.lstsq(basis, v, rcond=None)
    return -math.atan2(b, a) / w                 # v = A sin(w (t - delay))


def core_speed(seconds: float = 10.0) -> float:
    """Simulated seconds per CPU second of the core, the person pulling, the arm moving."""
    arm = _arm(task='guide')
    arm.start_task()
    start = time.process_time()
    for k in range(int(round(seconds / 0.01))):
        arm.command([0.02 * math.sin(k * 0.01), 0, 0, 0, 0, 0.05 * math.cos(k * 0.01)], 'gripper_link')
        arm.advance(0.01)
    return seconds / (time.process_time() - start)


def _diagnostics_of_arm_sim(node, timeout=10.0) -> dict:
    from diagnostic_msgs.msg import DiagnosticArray
    got = {}

    def on(msg):
        for status in msg.status:
            if 'arm_sim' in status.name:
                got.update({kv.key: kv.value for kv in status.values})
    sub = node.create_subscription(DiagnosticArray, '/diagnostics', on, 10)
    deadline = time.monotonic() + timeout
    while not got and time.monotonic() < deadline:
        time.sleep(0.05)
    node.destroy_subscription(sub)
    return got


def node_run(with_chain: bool) -> dict:
    """arm_sim's /diagnostics after the guide task, alone or with the chain around it."""
    from std_srvs.srv import SetBool, Trigger

    from phri_live.live_demo import SCRIPT_SECONDS as seconds
    from phri_live.live_demo import Operator, _node_commands, _stop
    commands = _node_commands(pipeline=False)
    procs = [subprocess.Popen(cmd) for cmd in (commands if with_chain else commands[-1:])]
    operator = Operator()
    try:
        if with_chain:
            if not operator.wait_for_chain(60) or not operator.wait_for(lambda: operator.wrenches, 30):
                raise RuntimeError('the chain did not come up')
            operator.call(SetBool, 'gripper_driver/grip', SetBool.Request(data=True))
            time.sleep(0.5)
            operator.call_until(Trigger, 'force_estimator/tare', Trigger.Request(), 10)
            operator.call_until(SetBool, 'compliance_controller/enable', SetBool.Request(data=True), 10)
        operator.call(Trigger, 'arm_sim/start_task', Trigger.Request())
        time.sleep(seconds)
        return _diagnostics_of_arm_sim(operator.node)
    finally:
        _stop(procs, False)
        operator.close()


def main():
    load = os.getloadavg()
    started = time.monotonic()
    crossings, overshoot = step_response()
    delays = {f: sine_delay(f) for f in FREQUENCIES}
    speed = core_speed()
    alone, chained = node_run(False), node_run(True)
    lines = [
        "## The arm's lag (lock-step, Franka's ready pose, a twist along gripper_link's X)", '',
        f'A step of {STEP} m/s: the Servo ramps the command at the Panda\'s acceleration limits; the arm '
        'follows through its joint controllers.', '',
        '| | commanded motion | actual motion | behind |', '|---|---|---|---|',
        *(f'| {int(100 * f)} % of the step | {1000 * c:.0f} ms | {1000 * a:.0f} ms | {1000 * (a - c):.0f} ms |'
          for f, (c, a) in crossings.items()),
        '', f'Overshoot of the actual velocity: {100 * overshoot:.1f} %.', '',
        f'Sines of {AMPLITUDE} m/s: the actual motion behind the twist (phase of a least-squares fit, '
        'after 3 s):', '',
        '| frequency | delay |', '|---|---|',
        *(f'| {f:g} Hz | {1000 * d:.1f} ms |' for f, d in delays.items()),
        '', '## Speed', '',
        '| | real-time factor | CPU per simulated second |', '|---|---|---|',
        f'| the core, lock-step (the guide task, a moving twist) | {speed:.1f} (as fast as it runs) | '
        f'{1 / speed:.3f} s |',
        f'| the node alone | {alone.get("real_time_factor", "?")} | {alone.get("cpu_per_sim_second", "?")} s '
        f'(late resyncs: {alone.get("late_resyncs", "?")}) |',
        f'| the node with the chain (`make demo`\'s four processes) | {chained.get("real_time_factor", "?")} | '
        f'{chained.get("cpu_per_sim_second", "?")} s (late resyncs: {chained.get("late_resyncs", "?")}) |',
        '', 'The node\'s real-time factor is simulated over wall time since it started (1.000: it kept '
        'real time); its CPU is the time its simulation thread spent per simulated second. Both depend '
        'on the load: see it above.']
    write_timed_results('arm_sim', 'bench.arm_sim: the simulated Panda\'s lag and speed',
                        f'{sys.executable.replace(os.getcwd() + "/", "")} -m bench.arm_sim', load, lines,
                        time.monotonic() - started)


if __name__ == '__main__':
    main()
