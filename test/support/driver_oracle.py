"""What the driver must publish for what a device sent: independent of the driver's parsers.

A taislab_v8 line is the firmware's degrees; its sample is those values converted to
radians (math.radians), in the contract's joint order. A C device 'S' log line is the
integers it encoded; its sample is µrad -> rad, mA -> A, duty x 10000 -> duty.
"""
import math

from hypothesis import strategies as st

V8_ORDER = []   # (finger, column) of each of the 12 fields: θ2, θ1 per finger, then θa
for finger in range(4):
    V8_ORDER += [(finger, 2), (finger, 1)]
V8_ORDER += [(finger, 0) for finger in range(4)]


def v8_expected(line: bytes) -> tuple:
    """The flat joint_states position tuple (finger-major, [θa, θ1, θ2]) of one line."""
    fields = line.decode('ascii').rstrip('\r\n').rstrip('\t').split('\t')
    assert len(fields) == 12
    joints = [[0.0] * 3 for _ in range(4)]
    for (finger, column), text in zip(V8_ORDER, fields):
        joints[finger][column] = math.radians(float(text))
    return tuple(v for row in joints for v in row)


def device_log(path):
    """Parse the C device's --log: (sent {seq: fields}, corrupt seqs, commands, watchdog count)."""
    sent, bad, commands, watchdog = {}, set(), [], 0
    with open(path) as log:
        for line in log:
            words = line.split()
            if not words or not line.endswith('\n'):
                continue
            kind, values = words[0], [int(w) for w in words[1:]]
            if kind == 'S':
                seq, status, ack, time_us, n = values[:5]
                fingers = [values[5 + 6 * i: 11 + 6 * i] for i in range(n)]
                sent[seq] = dict(status=status, ack=ack, time_us=time_us, fingers=fingers)
            elif kind in 'CT':
                bad.add(values[0])
            elif kind == 'K':
                commands.append(values)
            elif kind == 'W':
                watchdog += 1
    return sent, bad, commands, watchdog


def frame_expected(fields: dict):
    """(positions tuple, current tuple, pwm tuple) of one intact SAMPLE the device sent."""
    positions, current, pwm = [], [], []
    for pos, _vel, cur, duty, prox, dist in fields['fingers']:
        positions += [pos * 1e-6, prox * 1e-6, dist * 1e-6]
        current.append(cur * 1e-3)
        pwm.append(duty * 1e-4)
    return tuple(positions), tuple(current), tuple(pwm)


def mutate(data: bytes, edits):
    """Apply (kind, position, value) edits: 0 replaces, 1 deletes, 2 inserts a byte."""
    data = bytearray(data)
    for kind, position, value in edits:
        if not data:
            break
        i = position % len(data)
        if kind == 0:
            data[i] = value
        elif kind == 1:
            del data[i]
        else:
            data.insert(i, value)
    return bytes(data)


EDITS = st.lists(st.tuples(st.integers(0, 2), st.integers(0, 10 ** 6), st.integers(0, 255)), max_size=12)
