"""`make mutation` names tests by node id (setup.cfg's selection, test/support/mutation.py's
per-module prefixes): each must still name a test, or a renamed test silently breaks the
run (mutmut's stats run fails on an unknown node id) or leaves a module's mutants unmet."""
import configparser
import re

from test.support.mutation import TESTS_FOR_MODULE
from test.support.paths import REPO


def selection() -> list[str]:
    config = configparser.ConfigParser()
    config.read(REPO / 'setup.cfg')
    entries = config['mutmut']['pytest_add_cli_args_test_selection'].split()
    return [e.removeprefix('--deselect=') for e in entries if e.startswith(('test/', '--deselect=test/'))]


def functions_in(path: str) -> set[str]:
    return set(re.findall(r'^def (test_\w+)\(', (REPO / path).read_text(), re.MULTILINE))


def test_every_test_the_mutation_run_selects_exists():
    for entry in selection():
        path, _, name = entry.partition('::')
        assert (REPO / path).exists(), f'setup.cfg selects {entry}: no such file'
        if name:
            assert name.split('[')[0] in functions_in(path), f'setup.cfg selects {entry}: no such test'


def test_every_prefix_a_module_is_scored_by_names_a_test():
    for module, prefixes in TESTS_FOR_MODULE.items():
        for prefix in prefixes:
            path, _, name = prefix.partition('::')
            assert (REPO / path).exists(), f'{module}: {prefix}: no such file'
            assert not name or any(f.startswith(name.split('[')[0]) for f in functions_in(path)), \
                f'{module}: {prefix} names no test'
