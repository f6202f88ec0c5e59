"""Reading an MCAP file that ends early: a recording cut by a power loss or a kill.

Such a file has no summary, no footer and often a last chunk cut in two, so the `rosbags`
reader refuses it. `salvage` walks it from the start, record by record, the way it was
written, and keeps every message whose record is complete, including those at the front of
a cut chunk (zstd and lz4 chunks are decompressed as far as their bytes go). It stops at
the first record it cannot read and says where.

Record layout (MCAP specification): opcode u8, length u64, content; all little-endian.
"""
import struct
from dataclasses import dataclass, field
from pathlib import Path

from rosbags.rosbag2.metadata import parse_qos

MAGIC = b'\x89MCAP0\r\n'
OP_HEADER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK, OP_DATA_END, OP_FOOTER = 1, 3, 4, 5, 6, 0x0F, 2
_U16, _U32, _U64 = struct.Struct('<H'), struct.Struct('<I'), struct.Struct('<Q')
_MESSAGE_HEAD = struct.Struct('<HIQQ')       # channel id, sequence, log time, publish time
_CHUNK_HEAD = struct.Struct('<QQQI')         # start, end, uncompressed size, crc


class SalvageError(ValueError):
    """Not an MCAP file of ROS 2 messages at all."""


@dataclass
class SalvagedChannel:
    id: int
    topic: str
    msgtype: str
    encoding: str
    qos: list
    msgdef: str = ''


@dataclass
class Salvaged:
    path: Path
    channels: dict = field(default_factory=dict)     # id -> SalvagedChannel
    messages: list = field(default_factory=list)     # (channel id, log time ns, bytes), file order
    complete: bool = False                            # the footer was reached
    stopped_at: int = 0                               # byte offset where reading stopped
    reason: str = ''


def _string(buf: memoryview, pos: int) -> tuple[str, int]:
    (n,) = _U32.unpack_from(buf, pos)
    end = pos + 4 + n
    if end > len(buf):
        raise struct.error('string past the record end')
    return bytes(buf[pos + 4:end]).decode(), end


def _channel_metadata(buf: memoryview, pos: int) -> dict:
    (size,) = _U32.unpack_from(buf, pos)
    pos, end, out = pos + 4, pos + 4 + size, {}
    while pos < end:
        key, pos = _string(buf, pos)
        out[key], pos = _string(buf, pos)
    return out


class _Walker:
    def __init__(self, result: Salvaged):
        self.result = result
        self.schemas: dict[int, tuple[str, str]] = {}

    def records(self, buf: memoryview, base: int, partial_ok: bool) -> int:
        """Handle the records of `buf`; returns the offset after the last complete one."""
        pos = 0
        while pos < len(buf):
            if pos + 9 > len(buf):
                return pos
            op = buf[pos]
            (size,) = _U64.unpack_from(buf, pos + 1)
            start, end = pos + 9, pos + 9 + size
            if end > len(buf):
                if op == OP_CHUNK and partial_ok:
                    self._chunk(buf[start:], partial=True)
                self.result.stopped_at = base + pos
                self.result.reason = f'record at byte {base + pos} is cut short'
                return pos
            self._record(op, buf[start:end])
            pos = end
            if op == OP_FOOTER:
                self.result.complete = True
                return pos
        return pos

    def _record(self, op: int, content: memoryview):
        if op == OP_SCHEMA:
            (sid,) = _U16.unpack_from(content, 0)
            name, pos = _string(content, 2)
            _encoding, pos = _string(content, pos)
            data, _ = _string(content, pos)
            self.schemas[sid] = (name, data)
        elif op == OP_CHANNEL:
            cid, sid = struct.unpack_from('<HH', content, 0)
            topic, pos = _string(content, 4)
            encoding, pos = _string(content, pos)
            meta = _channel_metadata(content, pos)
            name, msgdef = self.schemas.get(sid, ('', ''))
            qos = parse_qos(meta['offered_qos_profiles']) if meta.get('offered_qos_profiles') else []
            self.result.channels[cid] = SalvagedChannel(cid, topic, name, encoding, qos, msgdef)
        elif op == OP_MESSAGE:
            cid, _seq, log_time, _pub = _MESSAGE_HEAD.unpack_from(content, 0)
            self.result.messages.append((cid, log_time, bytes(content[_MESSAGE_HEAD.size:])))
        elif op == OP_CHUNK:
            self._chunk(content, partial=False)

    def _chunk(self, content: memoryview, partial: bool):
        if len(content) < _CHUNK_HEAD.size + 4:
            return
        pos = _CHUNK_HEAD.size
        compression, pos = _string(content, pos)
        if pos + 8 > len(content):
            return
        pos += 8      # the compressed size: the bytes that are there are what counts
        data = _decompress(bytes(content[pos:]), compression, partial)
        # Inside a chunk a cut is expected only in a chunk that was itself cut.
        before = self.result.stopped_at, self.result.reason
        self.records(memoryview(data), 0, partial_ok=False)
        self.result.stopped_at, self.result.reason = before


def _decompress(data: bytes, compression: str, partial: bool) -> bytes:
    """The chunk's records; of a cut chunk, as many leading bytes as can be recovered."""
    if compression == '':
        return data
    if compression == 'zstd':
        try:
            from compression import zstd
        except ImportError:
            from backports import zstd
        decompressor = zstd.ZstdDecompressor()
    elif compression == 'lz4':
        from lz4.frame import LZ4FrameDecompressor
        decompressor = LZ4FrameDecompressor()
    else:
        raise SalvageError(f'unknown chunk compression {compression!r}')
    try:
        return decompressor.decompress(data)
    except Exception as exc:     # the codecs raise their own error types
        if partial:
            return b''
        raise SalvageError(f'a chunk does not decompress ({exc})') from exc


def salvage(path) -> Salvaged:
    """Every complete message of an MCAP file, complete or cut short."""
    path = Path(path)
    data = path.read_bytes()
    if not data.startswith(MAGIC):
        raise SalvageError(f'{path.name} is not an MCAP file (no MCAP magic at its start)')
    result = Salvaged(path)
    walker = _Walker(result)
    try:
        walker.records(memoryview(data)[len(MAGIC):], len(MAGIC), partial_ok=True)
    except (struct.error, UnicodeDecodeError, KeyError) as exc:
        raise SalvageError(f'{path.name}: a record is malformed ({exc})') from exc
    if not result.complete and not result.reason:
        result.stopped_at, result.reason = len(data), 'the file ends without its footer'
    return result
