"""Mutation testing of the ROS-free cores (`make mutation`; not part of `make test`).

mutmut (configured in setup.cfg's [mutmut]) puts one small bug at a time into each core
module and runs the fast tests that reach the mutated function; a mutant is killed when a
test fails (or it runs past mutmut's timeout). This module generates every mutant in a
clean `mutants/`, runs all of a module's mutants or, past a cap, every k-th (the report
says which), then scores each module: killed / (mutants run - the equivalent ones listed,
one by one with the reason, in bench/mutation_equivalent.yaml), and lists every survivor.
An entry there applies only while its mutant still makes the same change (the line it
names), so an exclusion cannot silently move to another mutant when the code changes.

    .venv/bin/python -m bench.mutation            # the whole run (about 20 minutes)
    .venv/bin/python -m bench.mutation --report   # re-score the last run's mutants/
    .venv/bin/python -m bench.mutation --modules compliance_controller/safety.py [--all]
        # while writing tests: those modules only (--all: every mutant, not the sample);
        # the report goes to mutants/report.md, bench/results/mutation.md is left alone
"""
import argparse
import contextlib
import io
import json
import math
import os
import resource
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass, field
from importlib.metadata import version
from pathlib import Path

import yaml

from bench.common import REPO, write_results

MUTANTS = REPO / 'mutants'
EQUIVALENT = REPO / 'bench' / 'mutation_equivalent.yaml'
LOG = MUTANTS / 'mutmut.log'
# The targets: the safety supervisor and the control law are held higher.
STRICT = {'compliance_controller/safety.py', 'compliance_controller/law.py'}
TARGET, STRICT_TARGET = 85.0, 90.0
KILLED = {1, 3, 24, -24, 36, 152, 255}  # a failing test, or mutmut's timeout
STATUS = {0: 'survived', 5: 'no test reaches it', 33: 'no test reaches it', None: 'not run'}
CAP, STRICT_CAP = 30, 120     # mutants run per module (see report())


def generate_mutants() -> dict[str, list[str]]:
    """Write every mutant of the configured modules into mutants/ (as `mutmut run` does
    first); returns {module path: [mutant names]}."""
    from mutmut.__main__ import create_mutants
    from mutmut.configuration import config
    from mutmut.utils.file_utils import copy_also_copy_files, copy_src_dir
    shutil.rmtree(MUTANTS, ignore_errors=True)
    MUTANTS.mkdir()
    cwd = os.getcwd()
    os.chdir(REPO)
    try:
        config()
        with contextlib.redirect_stdout(io.StringIO()):
            copy_src_dir()
            copy_also_copy_files()
            create_mutants(os.cpu_count() or 2)
    finally:
        os.chdir(cwd)
    return {module: sorted(codes, key=_natural) for module, codes in load_results().items()}


def sample(names: list[str], cap: int) -> list[str]:
    """All of a module's mutants, or `cap` of them evenly spaced in source order when there
    are more (so over all its functions; deterministic, so every run tests the same ones)."""
    if len(names) <= cap:
        return list(names)
    return [names[(i * (len(names) - 1)) // (cap - 1)] for i in range(cap)]


def cpu_seconds() -> float:
    """CPU time of this process and of every child process it has waited for."""
    me, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + children.ru_utime + children.ru_stime


def _process_cpu_seconds(pid: int) -> float:
    """CPU time of a running process and of the children it has waited for (/proc)."""
    fields = Path(f'/proc/{pid}/stat').read_text().rpartition(')')[2].split()
    return sum(int(x) for x in fields[11:15]) / os.sysconf('SC_CLK_TCK')   # utime .. cstime


def run_mutmut(chosen: list[str]) -> float:
    """Run mutmut on the chosen mutants; returns the CPU seconds it spent before testing
    the mutants (its stats and clean-test runs: one process at a time)."""
    mutmut = Path(sys.executable).with_name('mutmut')
    serial, seen = None, 0
    with open(LOG, 'w') as log:
        proc = subprocess.Popen([str(mutmut), 'run', '--max-children', str(os.cpu_count() or 2), *chosen],
                                cwd=REPO, stdout=log, stderr=subprocess.STDOUT)
        while proc.poll() is None:
            time.sleep(0.5)
            if serial is None:
                with open(LOG, 'rb') as text:
                    text.seek(max(0, seen - 64))
                    tail = text.read()
                seen += len(tail)
                if b'Running mutation testing' in tail:
                    with contextlib.suppress(OSError):
                        serial = _process_cpu_seconds(proc.pid)
    if proc.returncode != 0:
        sys.exit(f'mutmut run failed (exit {proc.returncode}); its output is in {LOG}')
    (MUTANTS / 'chosen.json').write_text(json.dumps(chosen))
    return serial or 0.0


def source_revision() -> str:
    """The commit the mutants were made from (and whether the tree differed from it)."""
    head = subprocess.run(['git', 'log', '-1', '--format=%h %s'], cwd=REPO, capture_output=True, text=True)
    dirty = subprocess.run(['git', 'status', '--porcelain', '--untracked-files=no'], cwd=REPO,
                           capture_output=True, text=True).stdout.strip()
    return head.stdout.strip()[:90] + (' (with uncommitted changes)' if dirty else '')


def load_results() -> dict[str, dict[str, int | None]]:
    """{module path: {mutant name: mutmut exit code}} from the run's .meta files."""
    results = {}
    for meta in sorted(MUTANTS.rglob('*.py.meta')):
        module = str(meta.relative_to(MUTANTS))[:-len('.meta')]
        results[module] = json.loads(meta.read_text())['exit_code_by_key']
    return results


def mutant_diff(name: str, module: str) -> str:
    from mutmut.mutation.diff_apply import get_diff_for_mutant
    cwd = os.getcwd()
    os.chdir(REPO)
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            return get_diff_for_mutant(name, path=module)
    finally:
        os.chdir(cwd)


def changed_lines(diff: str) -> list[str]:
    """The mutant's own lines (the '+' side of its diff), stripped."""
    return [line[1:].strip() for line in diff.splitlines()
            if line.startswith('+') and not line.startswith('+++')]


def load_equivalent() -> dict[str, dict]:
    if not EQUIVALENT.exists():
        return {}
    return yaml.safe_load(EQUIVALENT.read_text()) or {}


@dataclass
class ModuleScore:
    mutants: int                  # generated
    killed: int = 0
    counted: int = 0              # run, less the equivalent ones
    survivors: list = field(default_factory=list)    # (name, status, diff)
    excluded: list = field(default_factory=list)

    @property
    def percent(self) -> float:
        return 100.0 * self.killed / self.counted if self.counted else 100.0


def score(results, chosen: set[str], equivalent, modules=None) -> tuple[dict[str, ModuleScore], list]:
    """The modules' scores (all of them, or `modules`) and the equivalence entries that did
    not apply to a mutant run."""
    rows, applied = {}, set()
    for module, codes in results.items():
        if modules is not None and module not in modules:
            continue
        row = rows[module] = ModuleScore(len(codes))
        for name in sorted((n for n in codes if n in chosen), key=_natural):
            code = codes[name]
            if code in KILLED:
                row.killed += 1
                row.counted += 1
                continue
            diff = mutant_diff(name, module)
            entry = equivalent.get(name)
            if entry and entry['line'].strip() in changed_lines(diff):
                row.excluded.append(name)
                applied.add(name)
                continue
            row.counted += 1
            row.survivors.append((name, STATUS.get(code, f'exit {code}'), diff))
    generated = {name for codes in results.values() for name in codes}
    stale = [(name, 'no such mutant' if name not in generated else 'killed now, or its mutant changes another line')
             for name in equivalent if name not in applied
             and (name in chosen or (name not in generated and modules is None))]
    return rows, stale


def _natural(name: str):
    head, _, number = name.rpartition('__mutmut_')
    return head, int(number) if number.isdigit() else 0


def target_of(module: str) -> float:
    return STRICT_TARGET if module in STRICT else TARGET


def cap_of(module: str) -> int:
    return STRICT_CAP if module in STRICT else CAP


def _interval(killed: int, n: int) -> str:
    """95 % Wilson interval of the kill rate, for a sampled module."""
    if n == 0:
        return ''
    z, p = 1.96, killed / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return f'{100 * (centre - half):.0f}-{100 * min(1.0, centre + half):.0f} %'


def quiet_minutes(cpu: dict) -> float:
    """The run's wall time on an idle machine: its one-process-at-a-time part (making the
    mutants, mutmut's stats and clean-test runs) in full, the rest (the mutants, on every
    core) shared by the cores. An upper estimate: making the mutants uses every core too."""
    return (cpu['serial'] + (cpu['total'] - cpu['serial']) / (os.cpu_count() or 1)) / 60


def report(rows: dict[str, ModuleScore], stale, elapsed: float, load: tuple[str, str], cpu=None) -> list[str]:
    source = MUTANTS / 'source.txt'
    lines = [f'Mutants made from: {source.read_text().strip()}' if source.exists() else 'Mutants made from: unknown',
             '',
             f'mutmut {version("mutmut")}, configured in setup.cfg [mutmut] (modules, operators, tests); '
             'the tests each module\'s mutants meet: test/support/mutation.py. A mutant is killed when '
             'a test fails or it times out. Equivalent mutants are excluded one by one, each with its '
             'reason: bench/mutation_equivalent.yaml.',
             '',
             f'Modules with more than {CAP} mutants ({STRICT_CAP} for the control law and the safety '
             'supervisor) are scored on that many, evenly spaced in source order (the same ones every '
             'run), to fit the run in 20 minutes on this machine; the last column is then the 95 % '
             'interval of the whole module\'s kill rate.',
             '',
             f'Wall time: {elapsed / 60:.1f} min (generating the mutants and mutmut on {os.cpu_count()} '
             f'workers); load average (1, 5, 15 min) at the start: {load[0]}, at the end: {load[1]} '
             '(the machine is shared with other work).',
             '',
             *([f'CPU time of all its processes: {cpu["total"] / 60:.1f} min, {cpu["serial"] / 60:.1f} of them '
                'one process at a time (making the mutants, mutmut\'s stats and clean-test runs); on '
                f'this machine idle, that is about {quiet_minutes(cpu):.1f} min of wall time (the one-at-a-time '
                f'part in full, the rest shared by the {os.cpu_count()} cores).', ''] if cpu else []),
             '| module | mutants | run | killed | % | target | excluded as equivalent | 95 % interval |',
             '|---|---|---|---|---|---|---|---|']
    for module, row in rows.items():
        mark = 'met' if row.percent >= target_of(module) else '**not met**'
        run = row.counted + len(row.excluded)
        interval = _interval(row.killed, row.counted) if run < row.mutants else 'all run'
        lines.append(f'| {module} | {row.mutants} | {run} | {row.killed} | {row.percent:.1f} '
                     f'| {target_of(module):.0f} % {mark} | {len(row.excluded)} | {interval} |')
    if stale:
        lines += ['', 'Entries of bench/mutation_equivalent.yaml that did not apply (fix or remove them):', '']
        lines += [f'- `{name}`: {why}' for name, why in stale]
    lines += ['', '## Surviving mutants', '']
    for module, row in rows.items():
        if row.survivors:
            lines += [f'### {module} ({len(row.survivors)})', '']
            for name, status, diff in row.survivors:
                lines += [f'`{name}` ({status})', '', '```diff', *diff.splitlines()[2:], '```', '']
    return lines


def _load() -> str:
    return ', '.join(f'{x:.2f}' for x in os.getloadavg())


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--report', action='store_true', help="re-score the last run's mutants/ only")
    parser.add_argument('--modules', nargs='+', metavar='PATH',
                        help='only these modules (paths as in setup.cfg); the report goes to mutants/report.md')
    parser.add_argument('--all', action='store_true', help='with --modules: every mutant, not the sample')
    args = parser.parse_args(argv)
    if args.all and not args.modules:
        parser.error('--all needs --modules (the whole run samples, to fit its 20 minutes)')
    before = _load()
    start, cpu_start = time.monotonic(), cpu_seconds()
    if args.report:
        chosen = json.loads((MUTANTS / 'chosen.json').read_text())
        run = json.loads((MUTANTS / 'run.json').read_text())
        elapsed, before, after = run['elapsed'], run['load_before'], run['load_after']
        cpu = run.get('cpu')
        every = run.get('all', False)
    else:
        revision = source_revision()
        generated = generate_mutants()
        (MUTANTS / 'source.txt').write_text(revision + '\n')
        unknown = set(args.modules or ()) - set(generated)
        if unknown:
            sys.exit(f'not a mutated module: {", ".join(sorted(unknown))} (setup.cfg [mutmut] only_mutate)')
        chosen = [name for module, names in generated.items() if not args.modules or module in args.modules
                  for name in (names if args.all else sample(names, cap_of(module)))]
        serial = cpu_seconds() - cpu_start      # making the mutants
        serial += run_mutmut(chosen)
        elapsed, after = time.monotonic() - start, _load()
        cpu = {'total': cpu_seconds() - cpu_start, 'serial': serial}
        every = args.all
        (MUTANTS / 'run.json').write_text(json.dumps({'elapsed': elapsed, 'load_before': before,
                                                      'load_after': after, 'all': every, 'cpu': cpu}))
    results = load_results()
    modules = {module for module, codes in results.items() if any(name in codes for name in chosen)}
    whole = modules == set(results) and not every
    rows, stale = score(results, set(chosen), load_equivalent(), None if whole else modules)
    lines = report(rows, stale, elapsed, (before, after), cpu)
    if whole:
        write_results('mutation', 'Mutation testing of the ROS-free cores', lines)
    else:
        (MUTANTS / 'report.md').write_text('\n'.join(lines) + '\n')
        print('\n'.join(lines))
    killed = sum(row.killed for row in rows.values())
    counted = sum(row.counted for row in rows.values())
    below = [module for module, row in rows.items() if row.percent < target_of(module)]
    if below:
        print('below target: ' + ', '.join(below))
    print(f'mutation: {killed} of {counted} killed ({100.0 * killed / max(counted, 1):.1f} %)')
    return 1 if below or stale else 0


if __name__ == '__main__':
    sys.exit(main())
