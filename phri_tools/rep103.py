"""Rewrite a recording of the 4-finger gripper from the authors' wrench signs to REP 103.

The authors logged the Panda's external wrench as `force.x = −Fy`, `force.z = +Fz`,
`torque.z = −Mz` and estimated their own wrench in the same convention: no rotation maps
a right-handed frame that way, one axis is mirrored. The recordings say which
(docs/frames.md): `force.z` is positive for a push *into* the palm, while the contract's Z
points out of the palm toward the limb. So the physical wrench in `gripper_link` is the
recorded one with `force.z` negated, on `ground_truth/wrench` and on
`baseline/interaction_wrench` alike; every other message is copied byte for byte.

    python -m phri_tools.rep103 IN_BAG OUT_BAG

A converted bag says so in its metadata (`custom_data`), and converting it again is
refused, so the sign can never be flipped twice.
"""
import argparse
import sys
from pathlib import Path

import yaml
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode

from msg_conventions import names

from .bagio import TYPESTORE, WRENCH_TYPE, BagError, _open, copy_connections

CONVENTION_KEY = 'phri_gripper.wrench_convention'
CONVENTION = 'rep103'
# The authors' wrench topics: these carry the mirrored force.z.
AUTHORS_TOPICS = (names.bag_topic(names.GROUND_TRUTH_WRENCH),
                  names.bag_topic(names.BASELINE_WRENCH))


def is_converted(path) -> bool:
    """Whether the bag's metadata says it is already in the REP 103 convention."""
    metadata = Path(path) / 'metadata.yaml'
    if not metadata.exists():
        raise BagError(f'{path}: no metadata.yaml: not a rosbag2 bag directory')
    info = yaml.safe_load(metadata.read_text()).get('rosbag2_bagfile_information', {})
    return (info.get('custom_data') or {}).get(CONVENTION_KEY) == CONVENTION


def mirror_force_z(raw: bytes) -> bytes:
    """The CDR of a WrenchStamped with force.z negated (all else as it was)."""
    msg = TYPESTORE.deserialize_cdr(raw, WRENCH_TYPE)
    msg.wrench.force.z = -msg.wrench.force.z
    return bytes(TYPESTORE.serialize_cdr(msg, WRENCH_TYPE))


def convert(in_path, out_path) -> dict[str, int]:
    """Write out_path as in_path with the authors' force.z negated; {topic: messages changed}."""
    out_path = Path(out_path)
    if out_path.exists():
        raise BagError(f'{out_path}: already exists; choose a new output path')
    if is_converted(in_path):
        raise BagError(f'{in_path}: already in the REP 103 convention ({CONVENTION_KEY}); '
                       'converting it again would mirror force.z back')
    reader = _open(in_path)
    try:
        writer = Writer(out_path, version=9, storage_plugin=StoragePlugin.MCAP)
        writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)  # zstd chunks, as before
        writer.set_custom_data(CONVENTION_KEY, CONVENTION)
        writer.open()
        try:
            conn_map = copy_connections(reader, writer)
            changed = {conn.topic: 0 for conn in reader.connections
                       if conn.topic in AUTHORS_TOPICS and conn.msgtype == WRENCH_TYPE}
            for conn, log_time, raw in reader.messages():
                if conn.topic in changed and conn.msgtype == WRENCH_TYPE:
                    raw = mirror_force_z(raw)
                    changed[conn.topic] += 1
                writer.write(conn_map[conn.id], log_time, raw)
        finally:
            writer.close()
    finally:
        reader.close()
    return changed


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog='python -m phri_tools.rep103',
        description="Rewrite a recording's ground truth and baseline wrench from the authors' "
                    'sign convention (force.z positive into the palm) to REP 103.')
    parser.add_argument('in_bag')
    parser.add_argument('out_bag')
    args = parser.parse_args(argv)
    try:
        changed = convert(args.in_bag, args.out_bag)
    except BagError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 1
    for topic, count in changed.items():
        print(f'{topic}: force.z negated in {count} messages')
    return 0


if __name__ == '__main__':
    sys.exit(main())
