"""ROS 2 message definitions as the Foxglove protocol's `ros2msg` schemas: the type's .msg
text, then every type it uses, each after a line of 80 '=' and `MSG: pkg/Type` (the form
rosbag2's MCAP writer and the Foxglove app read). The .msg files come from the message
packages' share directories. No rclpy."""
import os
import re
import sys
from functools import lru_cache
from pathlib import Path

PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
              'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}
SEPARATOR = '=' * 80


class SchemaError(LookupError):
    """A message type whose definition is not installed."""


def split_type(type_name: str) -> tuple[str, str]:
    """'geometry_msgs/msg/Twist' (or 'geometry_msgs/Twist') -> ('geometry_msgs', 'Twist')."""
    parts = type_name.split('/')
    if len(parts) not in (2, 3) or (len(parts) == 3 and parts[1] != 'msg') or not all(parts):
        raise SchemaError(f'not a message type name: {type_name!r}')
    return parts[0], parts[-1]


def prefixes() -> list[Path]:
    """Where message packages install their share/ folders: the ament prefixes (a ROS
    install, a colcon workspace), then this Python's prefix (the PyPI wheels)."""
    ament = [Path(p) for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    return [*ament, Path(sys.prefix)]


@lru_cache(maxsize=None)
def msg_text(package: str, name: str) -> str:
    for prefix in prefixes():
        path = prefix / 'share' / package / 'msg' / f'{name}.msg'
        if path.is_file():
            return path.read_text()
    raise SchemaError(f'{package}/msg/{name}: no {name}.msg under share/{package}/msg of any prefix')


def field_types(text: str, package: str) -> list[tuple[str, str]]:
    """The non-primitive field types of a .msg text, as (package, name), in order."""
    found = []
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        base = re.sub(r'\[.*\]$', '', line.split()[0])
        base = re.sub(r'<=\d+$', '', base)
        if base in PRIMITIVES:     # constants are primitives too
            continue
        found.append(split_type(base) if '/' in base else (package, base))
    return found


@lru_cache(maxsize=None)
def ros2msg_schema(type_name: str) -> str:
    """The full ros2msg definition of `type_name`."""
    package, name = split_type(type_name)
    parts, seen, todo = [msg_text(package, name)], {(package, name)}, field_types(msg_text(package, name), package)
    while todo:
        dep = todo.pop(0)
        if dep in seen:
            continue
        seen.add(dep)
        text = msg_text(*dep)
        parts.append(f'{SEPARATOR}\nMSG: {dep[0]}/{dep[1]}\n{text}')
        todo += field_types(text, dep[0])
    return '\n'.join(parts)
