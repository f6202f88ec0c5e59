"""The C reference decoder (firmware/phri_frame/phri_frame.c), loaded with ctypes from a
shared library gcc builds into a temp dir, fed the host commands the Python side encodes,
and fuzzed with random and mutated bytes: it never crashes and never yields a command
that was not sent."""
import ctypes
import subprocess

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gripper_driver.protocols import make_protocol
from phri_live.emulators import FRAME_SOURCES
from test.support.driver_oracle import EDITS, mutate

MAX_FINGERS = 12


class Command(ctypes.Structure):          # phri_command_t
    _fields_ = [('type', ctypes.c_uint8), ('seq', ctypes.c_uint16), ('n_fingers', ctypes.c_uint8),
                ('value', ctypes.c_int16 * MAX_FINGERS), ('timeout_ms', ctypes.c_uint16)]

    def key(self):
        return (self.type, self.seq, self.n_fingers, tuple(self.value[:self.n_fingers]), self.timeout_ms)


@pytest.fixture(scope='module')
def lib(tmp_path_factory):
    out = tmp_path_factory.mktemp('phri_frame') / 'libphri_frame.so'
    subprocess.run(['gcc', '-std=c99', '-O1', '-g', '-Wall', '-Wextra', '-Werror', '-fPIC', '-shared',
                    '-o', str(out), str(FRAME_SOURCES / 'phri_frame.c')], check=True)
    library = ctypes.CDLL(str(out))
    library.phri_decoder_feed.restype = ctypes.c_int
    library.phri_crc32.restype = ctypes.c_uint32
    return library


class Decoder:
    def __init__(self, lib, n_fingers=4):
        self.lib = lib
        self.state = ctypes.create_string_buffer(4096)    # larger than phri_decoder_t
        lib.phri_decoder_init(self.state, ctypes.c_uint8(n_fingers))

    def feed(self, data: bytes):
        out, command = [], Command()
        for byte in data:
            if self.lib.phri_decoder_feed(self.state, ctypes.c_uint8(byte), ctypes.byref(command)):
                out.append(command.key())
        return out


def host_commands(n=4):
    proto = make_protocol('phri_frame_v1', n, heartbeat_timeout=0.5)
    frames = [proto.keepalive(), proto.close_pwm(0.28), proto.close_current(0.35), proto.open(0.15),
              proto.relax(), proto.keepalive()]
    expected = [(0x14, 0, 0, (), 500), (0x11, 1, n, (2800,) * n, 0), (0x12, 2, n, (350,) * n, 0),
                (0x10, 3, n, (1500,) * n, 0), (0x13, 4, 0, (), 0), (0x14, 5, 0, (), 500)]
    return frames, expected


def test_c_crc_matches_python(lib):
    import zlib
    data = b'123456789'
    assert lib.phri_crc32(data, len(data)) == zlib.crc32(data) == 0xCBF43926


def test_c_decoder_reads_what_python_encodes_even_between_garbage(lib):
    frames, expected = host_commands()
    decoder = Decoder(lib)
    stream = b'\x00\xa5\xa5\x5a\xff' + frames[0] + b'junk' + b''.join(frames[1:])
    assert decoder.feed(stream) == expected


def test_c_decoder_refuses_commands_for_another_finger_count(lib):
    frames, _ = host_commands(n=2)
    assert Decoder(lib, n_fingers=4).feed(frames[1]) == []


FUZZ = settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@FUZZ
@given(st.binary(max_size=600))
def test_fuzz_c_decoder_random_bytes(lib, data):
    for key in Decoder(lib).feed(data):      # no crash; anything decoded is well-formed
        assert key[0] in (0x10, 0x11, 0x12, 0x13, 0x14)
        assert key[2] in (0, 4)


@FUZZ
@given(EDITS)
def test_fuzz_c_decoder_mutated_commands_yield_only_sent_ones(lib, edits):
    frames, expected = host_commands()
    decoded = Decoder(lib).feed(mutate(b''.join(frames), edits))
    assert all(key in expected for key in decoded)
