"""Each node's parameters, written once: `<package>/parameters.yaml`, read by `load_spec`.

The file has the shape of generate_parameter_library's (which ros2_controllers use): under
the node's name one entry per parameter; a mapping with none of the fields below is a
namespace (`force_x: {gain: {...}}` is the parameter `force_x.gain`). An entry's fields:

    type           bool, int, double, string, or one of them with _array (bool_array, ...)
    default_value  the default: written here and nowhere else
    description    what `ros2 param describe` says
    read_only      true: set at start only (false, the default: changeable at run time)
    validation     bounds<>: [low, high]  every number within, both ends included (any
                                          number must be finite, bounds or not)
                   one_of<>: [[a, b]]     the choices; the node checks a choice where it
                                          makes it (an unknown backend is a configure error)
    unit           the number's unit (ours): in messages, descriptions and tables
    loosens        (ours) the run-time change that loosens safety: higher, lower,
                   switching_on, switching_off (a bool), any_change

`msg_conventions/parameters.yaml` holds what several nodes share (`gripper`, `frame_id`,
`diagnostics_period`, `max_input_age`): a node's entry of a shared name takes every field it
does not set from there, its default above all.

A value is checked by `Parameter.check`: the declared type (an integer is accepted for a
double), finite, within the bounds; a ParameterError is one line naming the parameter and
what it must be. Pure Python: the declaration on a node is `msg_conventions.ros.declare_parameters`;
`python -m msg_conventions.params --write` writes config/<node>.yaml and the parameter tables
of README.md and docs/ (between `<!-- parameters: <node> ... -->` and its end marker;
`summary` is the table of every node) from the specs; `--check` exits 1 if one differs.
"""
from __future__ import annotations

import argparse
import math
import re
import sys
from dataclasses import dataclass, field
from functools import cache
from importlib import resources
from pathlib import Path

import yaml

TYPES = {'bool': bool, 'int': int, 'double': float, 'string': str}
WORDS = {'bool': 'a boolean (true or false)', 'int': 'an integer',
         'double': 'a number (a double; an integer is accepted)', 'string': 'a string',
         'bool_array': 'a list of booleans', 'int_array': 'a list of integers',
         'double_array': 'a list of numbers', 'string_array': 'a list of strings'}
FIELDS = {'type', 'default_value', 'description', 'read_only', 'validation', 'unit', 'loosens'}
VALIDATIONS = {'bounds<>', 'one_of<>'}
LOOSENS = ('higher', 'lower', 'switching_on', 'switching_off', 'any_change')


class ParameterError(ValueError):
    """A parameter value a node cannot run with: one line naming it and what it must be."""


class SpecError(ValueError):
    """A parameters.yaml that does not say what a parameter is."""


def _short(value) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + '...'


@dataclass(frozen=True)
class Parameter:
    name: str
    type: str
    default: object
    description: str
    read_only: bool = False
    bounds: tuple[float, float] | None = None
    choices: tuple | None = None
    unit: str = ''
    loosens: str = ''

    @property
    def is_array(self) -> bool:
        return self.type.endswith('_array')

    @property
    def element(self) -> type:
        return TYPES[self.type.removesuffix('_array')]

    def check(self, value):
        """`value` as the declared type, finite and within the bounds; else ParameterError."""
        words = WORDS[self.type]
        if self.is_array != isinstance(value, (list, tuple)):
            raise ParameterError(f"parameter '{self.name}': expected {words}, got {_short(value)}")
        items = []
        for item in (value if self.is_array else [value]):
            if self.element is float and type(item) is int:
                item = float(item)
            if type(item) is not self.element:
                raise ParameterError(f"parameter '{self.name}': expected {words}, got "
                                     f'{type(item).__name__} {_short(value)}')
            items.append(item)
        self.within(items)
        return items if self.is_array else items[0]

    def within(self, value) -> None:
        """ParameterError unless every number of `value` is finite and within the bounds."""
        low, high = self.bounds or (-math.inf, math.inf)
        for item in (value if isinstance(value, (list, tuple)) else [value]):
            if isinstance(item, (bool, str)):
                continue
            if not (math.isfinite(item) and low <= item <= high):
                unit = f' {self.unit}' if self.unit else ''
                raise ParameterError(f"parameter '{self.name}': must be within [{low:g}, {high:g}]{unit}, "
                                     f'got {_short(item)}')

    def describe(self) -> str:
        """The descriptor's description: the text, the choices, the unit, and a writable
        number's run-time range."""
        text = self.description
        if self.choices:
            text += f', one of {list(self.choices)}'
        if self.unit:
            text += f' [{self.unit}]'
        if not self.read_only and self.bounds:
            low, high = (float(b) for b in self.bounds)
            text += f'; run-time changes within [{low}, {high}]'
        return text


@dataclass(frozen=True)
class Spec:
    """A node's parameters, in the file's order."""

    node: str
    parameters: dict[str, Parameter] = field(default_factory=dict)
    source: str = ''

    def __getitem__(self, name: str) -> Parameter:
        return self.parameters[name]

    def __iter__(self):
        return iter(self.parameters.values())

    def __contains__(self, name: str) -> bool:
        return name in self.parameters

    def default(self, name: str):
        value = self.parameters[name].default
        return list(value) if isinstance(value, list) else value

    def defaults(self) -> dict:
        return {p.name: self.default(p.name) for p in self}


def _parameter(name: str, entry: dict, where: str) -> Parameter:
    unknown = set(entry) - FIELDS
    if unknown:
        raise SpecError(f'{where}: {name}: unknown field(s) {sorted(unknown)}')
    for needed in ('type', 'default_value', 'description'):
        if needed not in entry:
            raise SpecError(f'{where}: {name}: no {needed}')
    if entry['type'] not in WORDS:
        raise SpecError(f"{where}: {name}: type {entry['type']!r} is not one of {list(WORDS)}")
    validation = entry.get('validation') or {}
    if set(validation) - VALIDATIONS:
        raise SpecError(f'{where}: {name}: unknown validation {sorted(set(validation) - VALIDATIONS)}')
    loosens = entry.get('loosens', '')
    if loosens and loosens not in LOOSENS:
        raise SpecError(f'{where}: {name}: loosens {loosens!r} is not one of {list(LOOSENS)}')
    bounds = validation.get('bounds<>')
    choices = validation.get('one_of<>')
    parameter = Parameter(name, entry['type'], entry['default_value'], str(entry['description']).strip(),
                          bool(entry.get('read_only', False)),
                          None if bounds is None else (float(bounds[0]), float(bounds[1])),
                          None if choices is None else tuple(choices[0]), str(entry.get('unit', '')), loosens)
    try:
        parameter.check(parameter.default)
    except ParameterError as exc:
        raise SpecError(f'{where}: the default of {exc}') from exc
    if parameter.choices and parameter.default not in parameter.choices:
        raise SpecError(f'{where}: {name}: the default {parameter.default!r} is not one of its choices')
    return parameter


def _entries(tree: dict, prefix: str = ''):
    """(name, entry) of every parameter of a tree, namespaces flattened with '.'."""
    for key, value in tree.items():
        if not isinstance(value, dict):
            raise SpecError(f'{prefix}{key}: not a mapping')
        if not value or set(value) & FIELDS:
            yield prefix + key, value
        else:
            yield from _entries(value, f'{prefix}{key}.')


def parse_spec(text: str, where: str, shared: Spec | None = None) -> Spec:
    tree = yaml.safe_load(text)
    if not isinstance(tree, dict) or len(tree) != 1:
        raise SpecError(f"{where}: one top-level key, the node's name")
    (node, entries), = tree.items()
    parameters = {}
    for name, entry in _entries(entries or {}):
        if shared is not None and name in shared:
            base = shared[name]
            entry = {**_fields(base), **entry}
        parameters[name] = _parameter(name, entry, where)
    return Spec(node, parameters, where)


def _fields(p: Parameter) -> dict:
    """A shared parameter as the fields of a file's entry."""
    fields = {'type': p.type, 'default_value': p.default, 'description': p.description,
              'read_only': p.read_only, 'unit': p.unit, 'loosens': p.loosens}
    validation = {}
    if p.bounds:
        validation['bounds<>'] = list(p.bounds)
    if p.choices:
        validation['one_of<>'] = [list(p.choices)]
    return {**fields, 'validation': validation}


def _read(package: str) -> tuple[str, str]:
    path = resources.files(package).joinpath('parameters.yaml')
    return path.read_text(), f'{package}/parameters.yaml'


SHARED_SPEC = parse_spec(*_read(__package__))


@cache
def load_spec(package: str) -> Spec:
    """The parameters of the node of `package` (its parameters.yaml, installed with it)."""
    return parse_spec(*_read(package), shared=SHARED_SPEC)


# The generator: config/<node>.yaml and the tables of README.md and docs/ from the specs ----
REPO = Path(__file__).resolve().parent.parent
BLOCK_START = '<!-- parameters: {} (generated from the spec: python -m msg_conventions.params --write) -->'
BLOCK_END = '<!-- end of generated parameters -->'
SUMMARY = 'summary'


def repository_specs(repo: Path = REPO) -> list[tuple[str, Spec]]:
    """(package, spec) of every `<package>/parameters.yaml` of the source tree."""
    found = []
    for path in sorted(repo.glob('*/parameters.yaml')):
        if path.parent.name != __package__:
            found.append((path.parent.name, parse_spec(path.read_text(), f'{path.parent.name}/parameters.yaml',
                                                       SHARED_SPEC)))
    return found


def config_text(spec: Spec, doc: str) -> str:
    header = (f'# Generated from {spec.source} by `python -m msg_conventions.params --write`:\n'
              f"# the node's defaults, for `--ros-args --params-file`. Descriptions, units and\n"
              f'# ranges: `ros2 param describe`, or {doc}.\n')
    body = {spec.node: {'ros__parameters': spec.defaults()}}
    return header + yaml.safe_dump(body, default_flow_style=False, sort_keys=True)


def _value(value) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return f'{value:.1f}' if value.is_integer() and abs(value) < 1e6 else f'{value:.6g}'
    if isinstance(value, list):
        return f'[{", ".join(_value(v) for v in value)}]'
    if isinstance(value, str):
        return value or "''"
    return str(value)


LOOSER = {'higher': 'higher loosens safety', 'lower': 'lower loosens safety',
          'switching_on': 'on loosens safety', 'switching_off': 'off loosens safety',
          'any_change': 'any change loosens safety'}


def _meaning(p: Parameter) -> str:
    text = p.description
    if p.choices:
        text += f'; one of {", ".join(f"`{_value(c)}`" for c in p.choices)}'
    return text.replace('|', '\\|')


def _run_time(p: Parameter) -> str:
    return 'no' if p.read_only else f'yes{"; " + LOOSER[p.loosens] if p.loosens else ""}'


def table(spec: Spec) -> str:
    """The node's parameters as a markdown table (a run-time column if any is writable)."""
    writable = any(not p.read_only for p in spec)
    rows = ['| parameter | default | range | ' + ('run time | ' if writable else '') + 'meaning |',
            '|---|---|---|' + ('---|' if writable else '') + '---|']
    for p in spec:
        low, high = p.bounds or (None, None)
        if p.type == 'int' and p.bounds:
            low, high = int(low), int(high)
        span = '' if p.bounds is None else f'[{_value(low)}, {_value(high)}]'
        unit = p.unit if p.unit != '1' else ''
        span = f'{span} {unit}'.strip()
        rows.append(f'| `{p.name}` | `{_value(p.default)}` | {span} | ' + (f'{_run_time(p)} | ' if writable else '')
                    + f'{_meaning(p)} |')
    return '\n'.join(rows)


def _grouped(spec: Spec) -> str:
    """The parameter names in order, a namespace's run of them as `force_x.{enabled, gain}`."""
    runs: list[tuple[str, list[str]]] = []
    for p in spec:
        head, _, tail = p.name.rpartition('.')
        if head and runs and runs[-1][0] == head:
            runs[-1][1].append(tail)
        else:
            runs.append((head, [tail]))
    return ', '.join(f'`{head}.{{{", ".join(tails)}}}`' if head else f'`{tails[0]}`' for head, tails in runs)


def summary(specs, docs: dict[str, str]) -> str:
    rows = ['| node | parameters (defaults, ranges and meanings in the doc) |', '|---|---|']
    rows += [f'| `{spec.node}` | {_grouped(spec)}: `{docs.get(spec.node, spec.source)}` |' for _, spec in specs]
    return '\n'.join(rows)


def _replace_blocks(text: str, tables: dict[str, str]) -> str:
    for node, body in tables.items():
        start = BLOCK_START.format(node)
        text = re.sub(f'{re.escape(start)}.*?{re.escape(BLOCK_END)}',
                      lambda _: f'{start}\n{body}\n{BLOCK_END}', text, flags=re.DOTALL)
    return text


def generated(repo: Path = REPO) -> dict[Path, str]:
    """Every generated file's path and the text it must have."""
    specs = repository_specs(repo)
    documents = [repo / 'README.md', *sorted((repo / 'docs').glob('*.md'))]
    docs = {}
    for path in documents:
        text = path.read_text()
        for _, spec in specs:
            if BLOCK_START.format(spec.node) in text and path.name != 'README.md':
                docs.setdefault(spec.node, str(path.relative_to(repo)))
    tables = {spec.node: table(spec) for _, spec in specs}
    tables[SUMMARY] = summary(specs, docs)
    files = {repo / 'config' / f'{spec.node}.yaml': config_text(spec, docs.get(spec.node, spec.source))
             for _, spec in specs}
    for path in documents:
        text = path.read_text()
        files[path] = _replace_blocks(text, tables)
    return files


def stale(repo: Path = REPO) -> list[Path]:
    """The generated files whose text differs from the specs'."""
    return [path for path, text in generated(repo).items() if not path.exists() or path.read_text() != text]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog='python -m msg_conventions.params', description=__doc__.split('\n')[0])
    parser.add_argument('--write', action='store_true', help='write the generated files')
    parser.add_argument('--check', action='store_true', help='exit 1 if a generated file differs')
    args = parser.parse_args(argv)
    if args.write:
        for path, text in generated().items():
            if not path.exists() or path.read_text() != text:
                path.write_text(text)
                print(f'wrote {path.relative_to(REPO)}')
        return 0
    differ = stale()
    for path in differ:
        print(f'{path.relative_to(REPO)} differs from the parameter specs: python -m msg_conventions.params --write')
    return 1 if differ and args.check else 0


if __name__ == '__main__':
    sys.exit(main())
