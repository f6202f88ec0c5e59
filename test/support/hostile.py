"""Inputs a careless or hostile user hands the tools and nodes: bags with impossible values,
broken or malicious model files, gripper descriptions that bomb a parser. Shared by the
bad-input tests and `bench.badinput`; every maker writes into a directory it is given.
"""
import json
import os
import shutil
import signal
import struct
import subprocess
import sys
import threading
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from test.support.paths import REPO

TYPESTORE = get_typestore(Stores.ROS2_KILTED)
JOINT_STATES = '/gripper/joint_states'
DESCRIPTION_4F = REPO / 'config' / 'grippers' / 'taislab_4f_compliant.yaml'


# -- processes -------------------------------------------------------------------------------
@dataclass
class Run:
    returncode: int
    stdout: str
    stderr: str
    seconds: float
    peak_mb: float

    @property
    def output(self) -> str:
        return self.stdout + self.stderr

    def error_lines(self) -> list[str]:
        return [line for line in self.stderr.splitlines() if line.strip()]


def _preexec(max_bytes):
    def preexec():
        # Ctrl-C as a shell starts a command: a SIGINT ignored in the test process (inherited
        # across exec) would make the command ignore Ctrl-C too; seen in the full suite.
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        if max_bytes is not None:
            import resource
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)   # a write past the limit fails (EFBIG)
            resource.setrlimit(resource.RLIMIT_FSIZE, (max_bytes, max_bytes))
    return preexec


# Polls for a file in a process of its own: a thread of the test process can be kept from
# running for seconds by the rest of a long suite, and then misses the moment.
_FILE_WATCHER = """import glob, os, signal, sys, time
pid, pattern = int(sys.argv[1]), sys.argv[2]
while not glob.glob(pattern):
    os.kill(pid, 0)               # gone: ProcessLookupError ends the watcher
    time.sleep(0.002)
os.kill(pid, signal.SIGINT)
"""


def run(args, timeout: float = 120.0, max_file_bytes: int | None = None, interrupt_when=None,
        env=None, until_output: str | None = None, while_running=None, interrupt_when_file=None) -> Run:
    """Run a command to its end; its wall time and peak resident memory (its own, by wait4).

    interrupt_when: a predicate polled every 10 ms; when true the process gets SIGINT
    (Ctrl-C). interrupt_when_file: a glob pattern; SIGINT once a file matches it (watched
    by a process of its own). until_output: SIGINT once this text appears in its output
    (a node that started), after while_running() returned, if given (what to do with the
    running node). max_file_bytes: RLIMIT_FSIZE, a disk that fills up after that many bytes
    per file.
    """
    start = time.monotonic()
    proc = subprocess.Popen([str(a) for a in args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, cwd=REPO, env=env,
                            preexec_fn=_preexec(max_file_bytes))
    file_watcher = None if interrupt_when_file is None else subprocess.Popen(
        [sys.executable, '-c', _FILE_WATCHER, str(proc.pid), str(interrupt_when_file)],
        stderr=subprocess.DEVNULL)
    chunks = {'out': [], 'err': []}
    readers = [threading.Thread(target=lambda s=stream, k=key: chunks[k].extend(s), daemon=True)
               for key, stream in (('out', proc.stdout), ('err', proc.stderr))]
    for reader in readers:
        reader.start()
    deadline = start + timeout

    def watch():
        signalled = False
        while proc.returncode is None and time.monotonic() < deadline:
            if not signalled and ((interrupt_when and interrupt_when()) or (
                    until_output and until_output in ''.join(chunks['out'] + chunks['err']))):
                if while_running is not None and not interrupt_when:
                    while_running()
                proc.send_signal(signal.SIGINT)
                signalled = True
            time.sleep(0.01)
        if proc.returncode is None and time.monotonic() >= deadline:
            proc.kill()
    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    if file_watcher is not None:
        file_watcher.kill()
        file_watcher.wait()
    for reader in readers:
        reader.join(timeout=5)
    watcher.join(timeout=1)
    return Run(proc.returncode, ''.join(chunks['out']), ''.join(chunks['err']),
               time.monotonic() - start, usage.ru_maxrss / 1024.0)


def partial_outputs(directory: Path) -> list[Path]:
    return sorted(Path(directory).glob('.*.partial-*'))


# -- bags ------------------------------------------------------------------------------------
def rewrite_bag(source, target, change_joint_state=None, keep=None) -> int:
    """Copy a bag message by message; change_joint_state(index, msg) may edit each
    joint_states message in place; keep(topic) picks topics (default all)."""
    count = 0
    with Reader(source) as reader, Writer(target, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connections = [c for c in reader.connections if keep is None or keep(c.topic)]
        out = {c.id: writer.add_connection(c.topic, c.msgtype, typestore=TYPESTORE) for c in connections}
        k = 0
        for conn, log_time, raw in reader.messages(connections=connections):
            if conn.topic == JOINT_STATES and change_joint_state is not None:
                msg = TYPESTORE.deserialize_cdr(raw, conn.msgtype)
                change_joint_state(k, msg)
                k += 1
                raw = bytes(TYPESTORE.serialize_cdr(msg, conn.msgtype))
            writer.write(out[conn.id], log_time, raw)
            count += 1
    return count


def bag_with_joint_value(source, target, value: float, every: int = 1, joint: int = 0) -> Path:
    """Every `every`-th joint_states sample gets `value` in one joint (1e308, NaN, ...)."""
    def change(k, msg):
        if k % every == 0:
            msg.position = np.array(msg.position)     # (deserialized arrays are read-only views)
            msg.position[joint] = value
    rewrite_bag(source, target, change)
    return Path(target)


def repeat_joint_states(source, target, times: int) -> Path:
    """A long bag: the joint_states of `source` `times` over, one after the other in log time."""
    with Reader(source) as reader, Writer(target, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connections = [c for c in reader.connections if c.topic == JOINT_STATES]
        out = writer.add_connection(JOINT_STATES, connections[0].msgtype, typestore=TYPESTORE)
        messages = [(t, raw) for _, t, raw in reader.messages(connections=connections)]
        span = messages[-1][0] - messages[0][0] + 10_000_000
        for k in range(times):
            for log_time, raw in messages:
                writer.write(out, log_time + k * span, raw)
    return Path(target)


def metadata_alias_bomb(source, target) -> Path:
    """A copy of a bag whose metadata.yaml expands exponentially through YAML aliases."""
    shutil.copytree(source, target)
    metadata = Path(target) / 'metadata.yaml'
    bomb = ['x0: &x0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]']
    bomb += [f'x{i}: &x{i} [{", ".join([f"*x{i - 1}"] * 9)}]' for i in range(1, 9)]
    metadata.write_text(metadata.read_text() + '\n'.join(bomb) + '\n')
    return Path(target)


def corrupt_middle(source, target, n_bytes: int = 4096) -> Path:
    """A copy of a bag whose storage file has garbage in its middle."""
    shutil.copytree(source, target)
    mcap = next(Path(target).glob('*.mcap'))
    data = bytearray(mcap.read_bytes())
    middle = len(data) // 2
    data[middle:middle + n_bytes] = os.urandom(min(n_bytes, len(data) - middle))
    mcap.write_bytes(bytes(data))
    return Path(target)


# -- serial input ----------------------------------------------------------------------------
def framed_sample(seq: int, **field) -> bytes:
    """A CRC-valid phri_frame_v1 SAMPLE of four fingers at rest, one field set on finger 1
    (e.g. servo_position=2**31 - 1: an INT32_MAX angle, current=-2**15: -32.8 A)."""
    from gripper_driver.protocols.framed import FINGER, RawSample, encode_sample
    fingers = np.zeros(4, dtype=FINGER)
    fingers['servo_position'], fingers['proximal'], fingers['distal'] = 600_000, 1_100_000, 1_300_000
    for key, value in field.items():
        fingers[key][0] = value
    return encode_sample(RawSample(seq=seq, status=1, ack_seq=0, time_us=seq * 2000, fingers=fingers))


# -- descriptions ----------------------------------------------------------------------------
def description_with(target, replace: dict[str, str]) -> Path:
    """The 4-finger description with some `key: value` lines replaced (by their key)."""
    lines = []
    for line in DESCRIPTION_4F.read_text().splitlines():
        key = line.split(':', 1)[0].strip()
        lines.append(f'{line[:len(line) - len(line.lstrip())]}{key}: {replace[key]}'
                     if key in replace and ':' in line else line)
    Path(target).write_text('\n'.join(lines) + '\n')
    return Path(target)


def alias_bomb_description(target, levels: int = 9) -> Path:
    """A 'billion laughs' in one numeric key: each level lists the previous one nine times."""
    text = DESCRIPTION_4F.read_text().replace('  a: 0.040', '  a: *l8' if levels == 9 else '  a: 0.040')
    bomb = ['bomb_0: &l0 [0.04, 0.04, 0.04, 0.04, 0.04, 0.04, 0.04, 0.04, 0.04]']
    bomb += [f'bomb_{i}: &l{i} [{", ".join([f"*l{i - 1}"] * 9)}]' for i in range(1, levels)]
    Path(target).write_text('\n'.join(bomb) + '\n' + text)
    return Path(target)


def deep_description(target, depth: int = 20_000) -> Path:
    text = DESCRIPTION_4F.read_text().replace('  a: 0.040', '  a: ' + '[' * depth + ']' * depth)
    Path(target).write_text(text)
    return Path(target)


# -- model files -----------------------------------------------------------------------------
def load_model_file(path) -> tuple[dict, dict]:
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    return json.loads(str(arrays.pop('header'))), arrays


def save_model_file(target, header, arrays) -> Path:
    with open(target, 'wb') as f:
        np.savez_compressed(f, header=np.array(json.dumps(header) if not isinstance(header, str)
                                               else header), **arrays)
    return Path(target)


def model_variant(source, target, change) -> Path:
    """A copy of a model file after change(header, arrays) edited it in place."""
    header, arrays = load_model_file(source)
    arrays = {k: v.copy() for k, v in arrays.items()}
    change(header, arrays)
    return save_model_file(target, header, arrays)


def zip_bomb_model(source, target, inflated_bytes: int = 1 << 30) -> Path:
    """A valid model plus one array that inflates from ~1 MB to `inflated_bytes` of zeros."""
    shutil.copyfile(source, target)
    n = inflated_bytes // 8
    header = {'descr': '<f8', 'fortran_order': False, 'shape': (n,)}
    text = repr(header).encode('latin1')
    pad = 64 - (10 + len(text) + 1) % 64
    npy_head = b'\x93NUMPY\x01\x00' + struct.pack('<H', len(text) + pad + 1) + text + b' ' * pad + b'\n'
    with zipfile.ZipFile(target, 'a', compression=zipfile.ZIP_DEFLATED, compresslevel=9) as archive:
        with archive.open('bomb.npy', 'w', force_zip64=True) as member:
            member.write(npy_head)
            zeros = bytes(1 << 22)
            for _ in range(inflated_bytes // len(zeros)):
                member.write(zeros)
    return Path(target)


def model_edits() -> dict:
    """Edits by name, change(header, arrays): each makes a model file load must refuse.
    (For a model with a forest and a linear stage: `hybrid --regressor forest`.)"""
    def arrays_set(key, func):
        return lambda header, arrays: arrays.__setitem__(key, func(arrays[key]))

    def header_set(path, value):
        def change(header, arrays):
            node = header
            for key in path[:-1]:
                node = node[key]
            node[path[-1]] = value
        return change

    def header_drop(key):
        return lambda header, arrays: header.pop(key)

    def bump(value, index=0, to=10**6):
        value = value.copy()
        value.flat[index] = to
        return value

    def set_float(to, index=0):
        return lambda value: bump(value.astype(float), index, to)

    return {
        'linear column out of range': arrays_set('linear_columns', bump),
        'forest feature out of range': arrays_set('forest_feature', bump),
        'forest child out of range': arrays_set('forest_left', bump),
        'forest root out of range': arrays_set('forest_roots', bump),
        'forest depth 1e12': arrays_set('forest_depth', lambda v: np.array(10**12)),
        'NaN coefficient': arrays_set('linear_coef', set_float(np.nan)),
        'infinite leaf value': arrays_set('forest_value', set_float(np.inf)),
        'zero scale': arrays_set('linear_x_scale', set_float(0.0)),
        'float indices': arrays_set('forest_left', lambda v: v.astype(float)),
        'wrong coefficient shape': arrays_set('linear_coef', lambda v: v[:, :1]),
        'non-positive sample period': header_set(('feature_spec', 'sample_period'), 0.0),
        'negative sample period': header_set(('feature_spec', 'sample_period'), -0.01),
        'unknown method': header_set(('method',), 'magic'),
        'missing key': header_drop('feature_spec'),
        'unknown spec key': header_set(('feature_spec', 'evil'), 1),
    }


def raw_header_model(source, target, header_text: str) -> Path:
    """The arrays of a model with its header replaced by any text (JSON null, a list, ...)."""
    _, arrays = load_model_file(source)
    return save_model_file(target, header_text, arrays)
