"""Reading files a user hands us, within limits: size first, then a parser that cannot be
made to expand (YAML aliases), recurse without bound (deep nesting) or run code.

Every error is one line, names the file, and quotes at most a short excerpt of a value
(`excerpt`): an error message is never built from a whole, possibly huge, value.
"""
import json
import reprlib
from pathlib import Path

import yaml

EXCERPT_CHARS = 60
MAX_DEPTH = 32          # nesting of mappings and lists; a description needs 3, a header 4
_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxstring, _REPR.maxother = 2, 40, 40
_REPR.maxlist = _REPR.maxtuple = _REPR.maxdict = _REPR.maxset = 4


class UntrustedInputError(ValueError):
    """A file too large, too deep, not parseable or using a construct we refuse."""


def excerpt(value, limit: int = EXCERPT_CHARS) -> str:
    """repr(value), bounded in work and length, whatever the value's size."""
    text = _REPR.repr(value)
    return text if len(text) <= limit else text[:limit - 3] + '...'


def clip(text: str, limit: int = 120) -> str:
    """A message (e.g. a library's exception text) cut to `limit` characters, on one line."""
    text = ' '.join(str(text).split())
    return text if len(text) <= limit else text[:limit - 3] + '...'


def read_bounded(path, max_bytes: int, what: str = 'file') -> bytes:
    """The bytes of `path`, refusing anything larger than max_bytes before reading it."""
    path = Path(path)
    try:
        size = path.stat().st_size
        if path.is_dir():
            raise UntrustedInputError(f'{path}: is a directory, not a {what}')
        if size > max_bytes:
            raise UntrustedInputError(f'{path}: {size} bytes; a {what} has at most {max_bytes}')
        with open(path, 'rb') as f:
            data = f.read(max_bytes + 1)
    except FileNotFoundError as exc:
        raise UntrustedInputError(f'{path}: cannot read: no such {what}') from exc
    except OSError as exc:
        raise UntrustedInputError(f'{path}: cannot read: {exc.strerror or exc}') from exc
    if len(data) > max_bytes:           # grew while we looked, or a device file
        raise UntrustedInputError(f'{path}: more than {max_bytes} bytes; a {what} has fewer')
    return data


class BoundedSafeLoader(yaml.SafeLoader):
    """yaml.SafeLoader that refuses anchors and aliases (the 'billion laughs' expansion)
    and mappings or lists nested deeper than `max_depth`, before building them."""

    max_depth = MAX_DEPTH

    def __init__(self, stream):
        super().__init__(stream)
        self._depth = 0

    def _refuse(self, why: str, mark):
        raise yaml.MarkedYAMLError(problem=why, problem_mark=mark)

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            self._refuse('anchors (&name) and aliases (*name) are not allowed', self.peek_event().start_mark)
        event = self.peek_event()
        if getattr(event, 'anchor', None) is not None:
            self._refuse('anchors (&name) and aliases (*name) are not allowed', event.start_mark)
        if isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
            self._depth += 1
            if self._depth > self.max_depth:
                self._refuse(f'nested deeper than {self.max_depth} levels', event.start_mark)
        try:
            return super().compose_node(parent, index)
        finally:
            if isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
                self._depth -= 1


def load_yaml(path, max_bytes: int, what: str = 'YAML file', max_depth: int = MAX_DEPTH):
    """Parse a YAML file within limits; UntrustedInputError (one line) otherwise."""
    data = read_bounded(path, max_bytes, what)
    try:
        text = data.decode('utf-8')
    except UnicodeDecodeError as exc:
        raise UntrustedInputError(f'{path}: not UTF-8 text (byte {exc.start})') from exc
    loader = BoundedSafeLoader(text)
    loader.max_depth = max_depth
    try:
        return loader.get_single_data()
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        where = f'line {mark.line + 1}, column {mark.column + 1}: ' if mark else ''
        raise UntrustedInputError(f'{path}: not valid YAML for a {what}: {where}{exc.problem}') from exc
    except yaml.YAMLError as exc:
        raise UntrustedInputError(f'{path}: not valid YAML for a {what}: {clip(exc)}') from exc
    except (ValueError, RecursionError, OverflowError) as exc:    # e.g. an int of 10^5 digits
        raise UntrustedInputError(f'{path}: not a valid {what}: {clip(exc)}') from exc
    finally:
        loader.dispose()


def load_json_text(text, source: str, what: str = 'JSON text', max_bytes: int = 1 << 20,
                   max_depth: int = MAX_DEPTH):
    """Parse JSON within limits (size, nesting); UntrustedInputError (one line) otherwise."""
    if len(text) > max_bytes:
        raise UntrustedInputError(f'{source}: {what} of {len(text)} characters; at most {max_bytes}')
    if _bracket_depth(text) > max_depth:
        raise UntrustedInputError(f'{source}: {what} nested deeper than {max_depth} levels')
    try:
        return json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise UntrustedInputError(f'{source}: {what} is not valid JSON: {clip(exc)}') from exc


def _bracket_depth(text: str) -> int:
    """Upper bound of JSON nesting from brackets outside strings (linear, no recursion)."""
    depth = deepest = 0
    in_string = escaped = False
    for ch in text:
        if in_string:
            if escaped:
                escaped = False
            elif ch == '\\':
                escaped = True
            elif ch == '"':
                in_string = False
        elif ch == '"':
            in_string = True
        elif ch in '[{':
            depth += 1
            deepest = max(deepest, depth)
        elif ch in ']}':
            depth -= 1
    return deepest
