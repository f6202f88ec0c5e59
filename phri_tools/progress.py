"""One progress bar for a long offline command, on stderr, only when stderr is a terminal.

The cores know nothing of terminals: they take a callback `progress(done, total)` for their
own loop. A command makes one `Progress` with its total work in units it chooses (bags,
folds, ...) and hands each stage `bar.part(units)`, a callback that moves the one bar
through that stage's share. Redirected or piped (a log file, a test), it writes nothing;
`with Progress(...)` clears its line at the end, so what follows starts on a clean line.
"""
import sys
import time

WIDTH = 30              # characters of the bar itself
MIN_INTERVAL = 0.1      # s between redraws: a bar updated per sample must not cost its loop


class Progress:
    def __init__(self, label: str, total: float, stream=None):
        self.label, self.total = label, float(total)
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = _is_terminal(self.stream)
        self.done = 0.0
        self._next_part = 0.0
        self._started = time.monotonic()
        self._drawn_at = 0.0
        self._width = 0

    def part(self, units: float, note: str = ''):
        """A `progress(done, total)` callback that covers the next `units` of the bar."""
        start = self._next_part
        self._next_part += units

        def progress(done, total):
            self.update(start + units * (done / total if total else 1.0), note)
        return progress

    def update(self, done: float, note: str = ''):
        self.done = min(max(done, self.done), self.total)
        if not self.enabled:
            return
        now = time.monotonic()
        if self.done < self.total and now - self._drawn_at < MIN_INTERVAL:
            return
        self._drawn_at = now
        fraction = self.done / self.total if self.total else 1.0
        filled = int(round(fraction * WIDTH))
        line = (f'{self.label} [{"#" * filled}{"." * (WIDTH - filled)}] {100 * fraction:3.0f} % '
                f'{now - self._started:.0f} s {note}').rstrip()
        self._write('\r' + line.ljust(self._width))
        self._width = len(line)

    def close(self):
        if self.enabled and self._width:
            self._write('\r' + ' ' * self._width + '\r')
            self._width = 0

    def _write(self, text: str):
        try:
            self.stream.write(text)
            self.stream.flush()
        except (OSError, ValueError):      # the terminal went away: a bar is not worth an error
            self.enabled = False

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _is_terminal(stream) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False
