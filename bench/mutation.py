"""Mutation testing of the ROS-free cores (`make mutation`; not part of `make test`).

mutmut (configured in setup.cfg's [mutmut]) puts one small bug at a time into each core
module and runs the fast tests that reach the mutated function; a mutant is killed when a
test fails (or it runs past mutmut's timeout). This module runs mutmut from a clean
`mutants/`, then scores each module: killed / (mutants - the equivalent ones listed, one by
one with the reason, in bench/mutation_equivalent.yaml), and lists every survivor.
An entry there applies only while its mutant still makes the same change (the line it
names), so an exclusion cannot silently move to another mutant when the code changes.

    .venv/bin/python -m bench.mutation            # the whole run (about 20 minutes)
    .venv/bin/python -m bench.mutation --report   # re-score the last run's mutants/
"""
import argparse
import contextlib
import io
import json
import os
import shutil
import subprocess
import sys
import time
from collections import defaultdict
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


def run_mutmut() -> float:
    """A clean run of mutmut; returns its wall time in seconds."""
    shutil.rmtree(MUTANTS, ignore_errors=True)
    MUTANTS.mkdir()
    mutmut = Path(sys.executable).with_name('mutmut')
    start = time.monotonic()
    with open(LOG, 'w') as log:
        done = subprocess.run([str(mutmut), 'run', '--max-children', str(os.cpu_count() or 2)],
                              cwd=REPO, stdout=log, stderr=subprocess.STDOUT)
    elapsed = time.monotonic() - start
    if done.returncode != 0:
        sys.exit(f'mutmut run failed (exit {done.returncode}); its output is in {LOG}')
    return elapsed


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
    return yaml.safe_load(EQUIVALENT.read_text()) or {} if EQUIVALENT.exists() else {}


def score(results, equivalent):
    """Per module: killed, counted, survivors [(name, diff)], excluded names, stale entries."""
    rows, stale = {}, []
    for module, codes in results.items():
        killed, survivors, excluded = 0, [], []
        for name, code in sorted(codes.items(), key=lambda kv: _natural(kv[0])):
            if code in KILLED:
                killed += 1
                continue
            diff = mutant_diff(name, module)
            entry = equivalent.get(name)
            if entry and entry['line'].strip() in changed_lines(diff):
                excluded.append(name)
                continue
            survivors.append((name, STATUS.get(code, f'exit {code}'), diff))
        rows[module] = (killed, len(codes) - len(excluded), survivors, excluded)
    known = {name for codes in results.values() for name in codes}
    for name, entry in equivalent.items():
        applied = any(name in row[3] for row in rows.values())
        if not applied:
            stale.append((name, 'no such mutant' if name not in known else
                          f'the mutant no longer changes `{entry["line"]}`' if results else ''))
    return rows, stale


def _natural(name: str):
    head, _, number = name.rpartition('__mutmut_')
    return head, int(number) if number.isdigit() else 0


def target_of(module: str) -> float:
    return STRICT_TARGET if module in STRICT else TARGET


def report(rows, stale, elapsed: float | None, load: tuple[str, str]) -> list[str]:
    lines = ['mutmut ' + _mutmut_version() + ' (setup.cfg [mutmut]: the modules and the tests it runs); '
             'a mutant counts as killed when a test fails or it times out. Equivalent mutants '
             'excluded one by one: bench/mutation_equivalent.yaml.', '']
    if elapsed is not None:
        lines += [f'Wall time of `mutmut run --max-children {os.cpu_count()}`: {elapsed / 60:.1f} min; '
                  f'load average (1, 5, 15 min) before: {load[0]}, after: {load[1]} '
                  '(the machine was shared with other work).', '']
    lines += ['| module | killed | of | % | target | excluded as equivalent |', '|---|---|---|---|---|---|']
    for module, (killed, counted, _, excluded) in rows.items():
        pct = 100.0 * killed / counted if counted else 100.0
        mark = 'met' if pct >= target_of(module) else '**not met**'
        lines.append(f'| {module} | {killed} | {counted} | {pct:.1f} | {target_of(module):.0f} % {mark} '
                     f'| {len(excluded)} |')
    if stale:
        lines += ['', 'Entries of bench/mutation_equivalent.yaml that no longer apply (fix or remove them):', '']
        lines += [f'- `{name}`: {why}' for name, why in stale]
    lines += ['', '## Surviving mutants', '']
    for module, (_, _, survivors, _) in rows.items():
        if not survivors:
            continue
        lines += [f'### {module} ({len(survivors)})', '']
        for name, status, diff in survivors:
            lines += [f'`{name}` ({status})', '', '```diff', *diff.splitlines()[2:], '```', '']
    return lines


def _mutmut_version() -> str:
    from importlib.metadata import version
    return version('mutmut')


def _load() -> str:
    return ', '.join(f'{x:.2f}' for x in os.getloadavg())


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--report', action='store_true', help="re-score the last run's mutants/ only")
    args = parser.parse_args(argv)
    before = _load()
    elapsed = None if args.report else run_mutmut()
    if not MUTANTS.exists():
        sys.exit('no mutants/: run without --report first')
    rows, stale = score(load_results(), load_equivalent())
    write_results('mutation', 'Mutation testing of the ROS-free cores',
                  report(rows, stale, elapsed, (before, _load())))
    killed = sum(row[0] for row in rows.values())
    counted = sum(row[1] for row in rows.values())
    below = [m for m, (k, n, _, _) in rows.items() if n and 100.0 * k / n < target_of(m)]
    if below:
        print('below target: ' + ', '.join(below))
    print(f'mutation: {killed} of {counted} killed ({100.0 * killed / max(counted, 1):.1f} %)')
    return 1 if below or stale else 0


if __name__ == '__main__':
    sys.exit(main())
