"""Leave-one-recording-out comparison on the real recordings (the learned estimators' accuracy table):
`phri evaluate --cv --importance` over bags/real/*, captured into bench/results/crossval.md,
then the hybrid with each regressor after its linear stage. Takes several minutes on 2 cores.
"""
import contextlib
import glob
import io

from phri_live.cli import main as phri

from .common import write_results


def evaluate(*args) -> str:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        phri(['evaluate', '--cv', *args, *sorted(glob.glob('bags/real/*/'))])
    return out.getvalue().rstrip()


def pooled_rows(report: str) -> list[str]:
    return [line for line in report.splitlines()[3:] if line.startswith('hybrid')][:1]


def main():
    main_report = evaluate('--methods', 'analytical,learned,hybrid', '--importance')
    variants = [row for regressor in ('forest', 'svr')
                for row in pooled_rows(evaluate('--methods', 'hybrid', '--regressor', regressor))]
    header = main_report.splitlines()[2]
    write_results('crossval', 'Estimators compared, leave-one-recording-out, real recordings', [
        'Equivalent: `.venv/bin/phri evaluate --cv --methods analytical,learned,hybrid '
        '--importance bags/real/*/`', '', '```', main_report, '```', '',
        'The hybrid with a forest or an SVR after its linear stage '
        '(`phri evaluate --cv --methods hybrid --regressor forest|svr bags/real/*/`):', '',
        '```', header, *variants, '```'])


if __name__ == '__main__':
    main()
