"""bench.badinput: every bad input of the issue, against the installed tools and nodes.

Each case runs the executables of `.venv/bin` (`phri`, `gripper_driver`, `force_estimator`,
`compliance_controller`) in their own processes, as a careless or hostile user would, and
checks what must hold: a one-line error (exit 2 for `phri`, 1 for a node) and no traceback,
no partial or replaced output, nothing impossible published or estimated. Per case: the
verdict, exit code, wall time and peak resident memory of the process (wait4), and the
first line of its error.

    .venv/bin/python -m bench.badinput        # writes bench/results/badinput.md
"""
import hashlib
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench.common import REPO, write_results
from phri_live.emulators import PtyPort
from test.support import hostile

BIN = Path(sys.executable).parent
PHRI = BIN / 'phri'
BAG = REPO / 'bags' / 'real' / 'interT1'
SAMPLES = 3932
CASES = []


def case(group: str, name: str):
    def register(func):
        CASES.append((group, name, func))
        return func
    return register


def digest(path: Path) -> str:
    path = Path(path)
    files = sorted(p for p in path.rglob('*') if p.is_file()) if path.is_dir() else [path]
    return hashlib.sha256(b''.join(f.read_bytes() for f in files)).hexdigest()


def phri(*args, **options) -> hostile.Run:
    return hostile.run([PHRI, *args], **options)


def node(executable: str, *params: str, **options) -> hostile.Run:
    args = [BIN / executable, '--ros-args', '-r', '__ns:=/gripper']
    for param in params:
        args += ['-p', param]
    return hostile.run(args, timeout=60, **options)


def one_line(run: hostile.Run, code: int = 2, needle: str = '') -> tuple[bool, str]:
    lines = run.error_lines() if code == 2 or code == 130 else [
        line for line in run.output.splitlines() if 'cannot start' in line]
    ok = (run.returncode == code and 'Traceback' not in run.output and len(lines) == 1
          and needle in (lines[0] if lines else ''))
    return ok, lines[0] if lines else run.output.strip().splitlines()[-1:]


# -- outputs --------------------------------------------------------------------------------
@case('outputs', 'train --output onto a bag\'s .mcap')
def _(d):
    before = digest(BAG)
    run = phri('train', '--force', '--output', BAG / 'interT1_0.mcap', BAG)
    ok, note = one_line(run, needle='input')
    return run, ok and digest(BAG) == before, note


@case('outputs', 'train over an existing model, no --force')
def _(d):
    model = d['model']
    before = digest(model)
    run = phri('train', '--output', model, BAG)
    ok, note = one_line(run, needle='--force')
    return run, ok and digest(model) == before, note


@case('outputs', 'train --force over a good model, disk full (4 KB file limit)')
def _(d):
    target = d['tmp'] / 'retrain.npz'
    shutil.copyfile(d['model'], target)
    before = digest(target)
    run = phri('train', '--force', '--method', 'hybrid', '--regressor', 'forest', '--output', target, BAG,
               max_file_bytes=4096)
    ok, note = one_line(run, needle='nothing written')
    loads = phri('estimate', '--method', 'hybrid', '--model', target, BAG, d['tmp'] / 'after_retrain')
    return run, ok and digest(target) == before and loads.returncode == 0, note


@case('outputs', 'estimate onto a full disk (a 256 KB filesystem, or a file limit)')
def _(d):
    full = d['tmp'] / 'full'
    full.mkdir()
    mounted = os.geteuid() == 0 and subprocess.run(
        ['mount', '-t', 'tmpfs', '-o', 'size=256k', 'tmpfs', str(full)], capture_output=True).returncode == 0
    try:
        run = phri('estimate', BAG, full / 'out', max_file_bytes=None if mounted else 64 * 1024)
        ok, note = one_line(run, needle='nothing written')
        clean = not (full / 'out').exists() and not hostile.partial_outputs(full)
    finally:
        if mounted:
            subprocess.run(['umount', str(full)], check=False)
    return run, ok and clean, f'{"tmpfs" if mounted else "RLIMIT_FSIZE"}: {note}'


@case('outputs', 'estimate interrupted by Ctrl-C while writing')
def _(d):
    out = d['work'] / 'out'
    run = phri('estimate', d['long'], out, interrupt_when=lambda: bool(hostile.partial_outputs(d['work'])))
    ok, note = one_line(run, code=130, needle='interrupted')
    clean = not out.exists() and not hostile.partial_outputs(d['work'])
    rerun = phri('estimate', d['long'], out)
    return run, ok and clean and rerun.returncode == 0, note


@case('outputs', 'estimate IN IN (output equal to input)')
def _(d):
    run = phri('estimate', '--force', BAG, BAG)
    return (run, *one_line(run, needle='input'))


@case('outputs', 'evaluate --plot with an unsupported extension')
def _(d):
    run = phri('evaluate', '--plot', d['tmp'] / 'plot.xyz', BAG)
    ok, note = one_line(run, needle='png')
    return run, ok and run.seconds < 10, note


@case('outputs', 'train --output a directory')
def _(d):
    run = phri('train', '--output', d['tmp'], BAG)
    return (run, *one_line(run, needle='is a directory'))


@case('outputs', 'train --output into a read-only directory')
def _(d):
    ro = d['tmp'] / 'ro'
    ro.mkdir()
    mounted = os.geteuid() == 0 and subprocess.run(
        ['mount', '-t', 'tmpfs', '-o', 'ro,size=64k', 'tmpfs', str(ro)], capture_output=True).returncode == 0
    if not mounted:
        ro.chmod(0o555)
    try:
        run = phri('train', '--output', ro / 'model.npz', BAG)
        ok, note = one_line(run, needle='not writable')
    finally:
        if mounted:
            subprocess.run(['umount', str(ro)], check=False)
    return run, ok, note


# -- bags -------------------------------------------------------------------------------------
@case('bags', 'a directory that is not a bag')
def _(d):
    run = phri('evaluate', d['tmp'])
    return (run, *one_line(run, needle='no metadata.yaml'))


@case('bags', 'an MCAP corrupted in the middle')
def _(d):
    run = phri('evaluate', hostile.corrupt_middle(BAG, d['tmp'] / 'corrupt'))
    return (run, *one_line(run, needle='damaged bag'))


@case('bags', 'metadata.yaml with a YAML alias bomb')
def _(d):
    run = phri('evaluate', hostile.metadata_alias_bomb(BAG, d['tmp'] / 'metabomb'))
    return (run, *one_line(run, needle='aliases'))


# -- descriptions -------------------------------------------------------------------------
@case('descriptions', 'alias bomb in one numeric key (phri)')
def _(d):
    run = phri('estimate', '--gripper', d['bomb'], BAG, d['tmp'] / 'o_bomb')
    return (run, *one_line(run, needle='aliases'))


@case('descriptions', 'alias bomb in one numeric key (force_estimator node)')
def _(d):
    run = node('force_estimator', f'gripper:={d["bomb"]}')
    return (run, *one_line(run, code=1, needle='aliases'))


@case('descriptions', 'YAML nested 20k deep')
def _(d):
    run = phri('estimate', '--gripper', hostile.deep_description(d['tmp'] / 'deep.yaml'), BAG, d['tmp'] / 'o')
    return (run, *one_line(run, needle='nested deeper'))


@case('descriptions', 'YAML nested 100k deep (beyond the size cap)')
def _(d):
    path = hostile.deep_description(d['tmp'] / 'deeper.yaml', depth=100_000)
    run = phri('estimate', '--gripper', path, BAG, d['tmp'] / 'o')
    return (run, *one_line(run, needle='at most 65536'))


@case('descriptions', 'impossible geometry (e = 0.9 m, d = 1 mm)')
def _(d):
    path = hostile.description_with(d['tmp'] / 'geometry.yaml', {'e': '0.9', 'd': '0.001'})
    run = phri('estimate', '--gripper', path, BAG, d['tmp'] / 'o')
    return (run, *one_line(run, needle="'geometry."))


# -- model files ------------------------------------------------------------------------------
def model_case(name, make):
    @case('models', name)
    def _(d):
        path = make(d)
        run = phri('estimate', '--method', 'hybrid', '--model', path, BAG, d['tmp'] / 'o_model')
        ok, note = one_line(run, needle=str(path))
        return run, ok and not (d['tmp'] / 'o_model').exists(), note


for _name, _edit in hostile.model_edits().items():
    model_case(_name, lambda d, e=_edit, n=_name: hostile.model_variant(
        d['forest'], d['tmp'] / f'{n.replace(" ", "_")}.npz', e))
for _name, _text in (('header JSON null', 'null'), ('header a JSON list', '[1, 2]'),
                     ('header truncated JSON', '{"format": ')):
    model_case(_name, lambda d, t=_text: hostile.raw_header_model(d['forest'], d['tmp'] / 'header.npz', t))
def _file(path: Path, content: bytes) -> Path:
    path.write_bytes(content)
    return path


model_case('empty file', lambda d: _file(d['tmp'] / 'empty.npz', b''))
model_case('truncated file', lambda d: _file(d['tmp'] / 'half.npz',
                                             d['forest'].read_bytes()[:d['forest'].stat().st_size // 2]))
model_case('zip bomb: 1 MB inflating to 1 GB', lambda d: d['zipbomb'])


# -- values -----------------------------------------------------------------------------------
@case('values', 'joint angle 1e308 rad in every tenth sample (estimate)')
def _(d):
    run = phri('estimate', d['huge'], d['tmp'] / 'o_huge')
    dropped = math.ceil(SAMPLES / 10)
    ok = run.returncode == 0 and f'(dropped: {dropped} out_of_range)' in run.stdout
    return run, ok, run.stdout.strip()


@case('values', 'one NaN joint in every tenth sample (train)')
def _(d):
    run = phri('train', '--output', d['tmp'] / 'nan_model.npz', d['nan'])
    ok = run.returncode == 0 and f'{math.ceil(SAMPLES / 10)} non_finite' in run.stdout
    return run, ok, run.stdout.strip()


@case('values', 'a 4-finger bag trains a 2-finger model')
def _(d):
    run = phri('train', '--gripper', 'uma_2f_rigid', '--method', 'learned', '--output', d['tmp'] / 'm2.npz', BAG)
    return (run, *one_line(run, needle='does not have'))


@case('values', 'evaluate an all-NaN bag')
def _(d):
    run = phri('evaluate', d['all_nan'])
    return (run, *one_line(run, needle='at least 100'))


@case('values', '1e308 rad and an INT32 angle on joint_states (force_estimator node)')
def _(d):
    outcome = {}
    run = node('force_estimator', until_output='estimating the interaction wrench',
               while_running=lambda: outcome.update(feed_estimator()))
    ok = (run.returncode == 0 and outcome.get('wrenches') == 3 and outcome.get('dropped_out_of_range') == '2'
          and run.output.count('dropping samples (out_of_range)') == 1)
    return run, ok, f'{outcome.get("wrenches")} wrenches for 3 good of 5; dropped_out_of_range ' \
                    f'{outcome.get("dropped_out_of_range")}'


@case('values', 'CRC-valid frames: INT32_MAX angle, -32.8 A (gripper_driver node)')
def _(d):
    port = d['tmp'] / 'tty_frame'
    device = PtyPort(port)
    outcome = {}
    try:
        run = node('gripper_driver', 'protocol:=phri_frame_v1', f'port:={port}', until_output='opened',
                   while_running=lambda: outcome.update(feed_framed_driver(device)))
    finally:
        device.close()
    ok = (run.returncode == 0 and outcome.get('dropped_out_of_range') == '200'
          and outcome.get('impossible_published') == 0 and outcome.get('joint_states', 0) >= 100
          and 'Traceback' not in run.output)
    return run, ok, (f'{outcome.get("joint_states")} joint_states, {outcome.get("impossible_published")} '
                     f'impossible; dropped_out_of_range {outcome.get("dropped_out_of_range")}')


@case('values', '3000 corrupt V8 lines of three causes (gripper_driver node log)')
def _(d):
    port = PtyPort(d['tmp'] / 'tty_v8')
    try:
        run = node('gripper_driver', 'protocol:=taislab_v8', f'port:={port.path}', until_output='opened',
                   while_running=lambda: feed_v8_garbage(port))
    finally:
        port.close()
    counts = [run.output.count(f'dropping input ({c})') for c in ('garbage', 'field_count', 'out_of_range')]
    return run, run.returncode == 0 and counts == [1, 1, 1], f'log lines per cause: {counts}'


# -- talking to the running nodes (rclpy, in this process) --------------------------------
def _diagnostics_value(probe, key: str, where: str, timeout: float = 10.0):
    found = {}

    def seen():
        for array in probe.diagnostics:
            for status in array.status:
                values = {kv.key: kv.value for kv in status.values}
                if where in status.name and key in values:
                    found['value'] = values[key]
        return 'value' in found
    probe.wait_until(seen, timeout)
    return found.get('value')


class _Probe:
    """An rclpy node of the bench's own: joint_states publisher, wrench and diagnostics sinks."""

    def __init__(self):
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import WrenchStamped
        from sensor_msgs.msg import JointState

        from msg_conventions import names
        from msg_conventions.ros import contract_qos
        from test.support.rosutil import TestNode
        self.tn = TestNode('badinput_probe')
        self.wrenches, self.joint_states, self.diagnostics = [], [], []
        node = self.tn.node
        self.publisher = node.create_publisher(JointState, names.JOINT_STATES, contract_qos())
        self.wrench_sub = node.create_subscription(WrenchStamped, names.INTERACTION_WRENCH,
                                                   self.wrenches.append, contract_qos())
        self.joint_sub = node.create_subscription(JointState, names.JOINT_STATES, self.joint_states.append,
                                                  contract_qos())
        node.create_subscription(DiagnosticArray, names.DIAGNOSTICS, self.diagnostics.append, 10)
        self.wait_until = self.tn.wait_until

    def close(self):
        self.tn.close()


def feed_estimator() -> dict:
    """Five samples to a running force_estimator: three real, one 1e308 rad, one -2147 rad."""
    from sensor_msgs.msg import JointState

    from msg_conventions import names
    from msg_conventions.ros import ns_to_stamp
    grasp = [0.45, 1.15, 0.80, 0.47, 1.28, 0.69, 0.53, 1.09, 1.26, 0.48, 1.04, 1.25]
    probe = _Probe()
    try:
        probe.tn.wait_matched(probe.publisher, probe.wrench_sub)
        probe.wait_until(lambda: False, 0.3)
        for k, change in enumerate([None, (7, 1e308), None, (2, -2147.48), None]):
            position = list(grasp)
            if change:
                position[change[0]] = change[1]
            msg = JointState(name=list(names.joint_names(4)), position=position)
            msg.header.stamp = ns_to_stamp(1_000_000 + k)
            probe.publisher.publish(msg)
        probe.wait_until(lambda: len(probe.wrenches) >= 3, 5.0)
        dropped = _diagnostics_value(probe, 'dropped_out_of_range', 'force_estimator')
        return {'wrenches': len(probe.wrenches), 'dropped_out_of_range': dropped}
    finally:
        probe.close()


def feed_framed_driver(device) -> dict:
    """400 CRC-valid frames to a running driver: every other one impossible."""
    probe = _Probe()
    try:
        probe.tn.wait_matched(probe.joint_sub)
        seq = 0
        for k in range(200):
            for field in ({}, ({'servo_position': 2 ** 31 - 1} if k % 2 else {'current': -2 ** 15})):
                seq += 1
                device.write(hostile.framed_sample(seq, **field))
            device.read()                     # (the heartbeats the driver sends)
            time.sleep(0.002)
        probe.wait_until(lambda: len(probe.joint_states) >= 200, 5.0)
        dropped = _diagnostics_value(probe, 'dropped_out_of_range', 'gripper_driver')
        impossible = sum(1 for m in probe.joint_states if max(map(abs, m.position)) > 3.2)
        return {'joint_states': len(probe.joint_states), 'impossible_published': impossible,
                'dropped_out_of_range': dropped}
    finally:
        probe.close()


def feed_v8_garbage(port):
    """3000 corrupt lines of three causes, between real lines, to a running V8 driver."""
    from phri_live.emulators import v8_line
    good = v8_line([60.0] * 12)
    for _ in range(1000):
        port.write(good + b'\xff\xfejunk\r\n' + b'1.0\t' * 13 + b'\r\n' + v8_line([60.0] * 11 + [150.0]))
        time.sleep(0.001)
    time.sleep(1.0)


# -- parameters -------------------------------------------------------------------------------
def parameter_case(executable, params, needle, code=1):
    @case('parameters', f'{executable} {" ".join(params)}')
    def _(d):
        if code == 0:
            run = node(executable, *params, until_output='ready')
            return run, run.returncode == 0 and 'cannot start' not in run.output, 'started'
        run = node(executable, *params)
        return (run, *one_line(run, code=1, needle=needle))


for _executable, _params, _needle, _code in (
        ('compliance_controller', ['force_limit:=50'], '', 0),
        ('compliance_controller', ['force_limit:=lots'], 'expected a number', 1),
        ('compliance_controller', ['diagnostics_period:=-1.0'], 'diagnostics_period', 1),
        ('compliance_controller', ['diagnostics_period:=0.0'], 'diagnostics_period', 1),
        ('force_estimator', ['diagnostics_period:=0.0'], 'diagnostics_period', 1),
        ('force_estimator', ['tare_window:=lots'], 'expected an integer', 1),
        ('gripper_driver', ['baud:=fast'], 'expected an integer', 1),
        ('gripper_driver', ['baud:=9999999999'], "'baud'", 1),
        ('gripper_driver', ['port:=/tmp/none', 'baud:=1'], 'needs at least 98000 baud', 1),
        ('gripper_driver', ['reconnect_period:=0'], 'reconnect_period', 1),
        ('gripper_driver', ['reconnect_period:=-1.0'], 'reconnect_period', 1),
        ('gripper_driver', ['diagnostics_period:=0.0'], 'diagnostics_period', 1)):
    parameter_case(_executable, _params, _needle, _code)


# -- inputs and the table -------------------------------------------------------------------
def prepare(tmp: Path) -> dict:
    d = {'tmp': tmp, 'work': tmp / 'work'}
    d['work'].mkdir()
    d['model'] = tmp / 'model.npz'
    d['forest'] = tmp / 'forest.npz'
    for path, extra in ((d['model'], []), (d['forest'], ['--regressor', 'forest'])):
        assert phri('train', '--method', 'hybrid', *extra, '--output', path, BAG).returncode == 0
    d['long'] = hostile.repeat_joint_states(BAG, tmp / 'long', times=15)
    d['bomb'] = hostile.alias_bomb_description(tmp / 'bomb.yaml')
    d['zipbomb'] = hostile.zip_bomb_model(d['forest'], tmp / 'zipbomb.npz', inflated_bytes=1 << 30)
    d['huge'] = hostile.bag_with_joint_value(BAG, tmp / 'huge', 1e308, every=10, joint=4)
    d['nan'] = hostile.bag_with_joint_value(BAG, tmp / 'nan', float('nan'), every=10, joint=4)
    d['all_nan'] = hostile.bag_with_joint_value(BAG, tmp / 'all_nan', float('nan'), every=1, joint=4)
    return d


def main() -> int:
    os.environ.setdefault('ROS_DOMAIN_ID', '47')
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    rows, failures = [], 0
    with tempfile.TemporaryDirectory(prefix='badinput_') as tmp:
        started = time.monotonic()
        inputs = prepare(Path(tmp))
        print(f'inputs made in {time.monotonic() - started:.0f} s')
        for group, name, func in CASES:
            run, ok, note = func(inputs)
            failures += not ok
            note = str(note).replace(tmp, '$TMP').replace(str(REPO), '$REPO').replace('|', '/').replace('\n', ' ')[:150]
            rows.append(f'| {group} | {name} | {"holds" if ok else "FAILS"} | {run.returncode} | '
                        f'{run.seconds:.2f} | {run.peak_mb:.0f} | {note} |')
            print(rows[-1], flush=True)
    lines = [f'{len(CASES)} cases, {len(CASES) - failures} hold, {failures} fail. Time: wall time of the '
             'process; memory: its peak resident set (wait4). `$TMP`: the run\'s temporary directory; '
             '`$REPO`: the repository.', '',
             '| group | case | verdict | exit | s | peak MB | what it said |', '|---|---|---|---|---|---|---|',
             *rows]
    write_results('badinput', 'Bad input: every case against the installed tools and nodes', lines)
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())
