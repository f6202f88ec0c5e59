"""Run every benchmark module in bench/."""
import importlib
import pkgutil
from pathlib import Path

for info in sorted(pkgutil.iter_modules([str(Path(__file__).parent)]), key=lambda m: m.name):
    # mutation: `make mutation`; chain_bare, chain_trace: processes bench.chain starts
    if info.name not in ('common', '__main__', 'mutation', 'chain_bare', 'chain_trace'):
        print(f'== bench.{info.name}')
        importlib.import_module(f'bench.{info.name}').main()
