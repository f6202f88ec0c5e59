"""The progress bar of the long offline commands: drawn on a terminal, silent otherwise."""
import os
import pty
import subprocess
import sys

from phri_tools.progress import Progress
from test.support.paths import REPO


def run_synth(out, stderr_tty: bool):
    args = [sys.executable, '-m', 'phri_live.cli', 'synth', '--duration', '3', str(out)]
    if not stderr_tty:
        return subprocess.run(args, cwd=REPO, capture_output=True, text=True, timeout=120).stderr
    leader, follower = pty.openpty()
    proc = subprocess.Popen(args, cwd=REPO, stdout=subprocess.DEVNULL, stderr=follower)
    os.close(follower)
    chunks = []
    while True:
        try:
            data = os.read(leader, 4096)
        except OSError:        # the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    os.close(leader)
    assert proc.wait(timeout=120) == 0
    return b''.join(chunks).decode()


def test_synth_draws_one_bar_on_a_terminal_and_nothing_into_a_pipe(tmp_path):
    drawn = run_synth(tmp_path / 'tty', stderr_tty=True)
    assert 'phri synth [' in drawn and '100 %' in drawn
    # One bar: redrawn in place on one line, cleared at the end.
    assert '\n' not in drawn.replace('\r\n', '\n').strip('\n') and drawn.endswith('\r')
    assert run_synth(tmp_path / 'pipe', stderr_tty=False) == ''


class Terminal:
    def __init__(self):
        self.text = ''

    def isatty(self):
        return True

    def write(self, text):
        self.text += text

    def flush(self):
        pass


def test_parts_move_one_bar_through_each_stage_in_turn():
    screen = Terminal()
    with Progress('job', 4, stream=screen) as bar:
        reading, fitting = bar.part(3, 'reading'), bar.part(1, 'fitting')
        for k in range(3):
            reading(k + 1, 3)
        assert bar.done == 3
        fitting(1, 1)
        assert bar.done == 4
        assert '100 %' in screen.text and 'fitting' in screen.text
    assert screen.text.endswith('\r')
