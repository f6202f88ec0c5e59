"""Outputs that appear whole or not at all: every file and bag the tools write.

`atomic_output(target, inputs, force, kind)` is a context manager that yields a temporary
path beside `target` (same directory, hence same filesystem); the caller writes there. Only
when the block finishes is the result flushed to disk and renamed onto `target`, so a reader
never sees a half-written output. An error, a full disk or Ctrl-C inside the block removes
the temporary and leaves `target` as it was (absent, or the old file under `--force`).

A bag (`kind='dir'`) is written into a fresh hidden directory beside the target, in a
subdirectory of the target's own name (rosbag2 names its storage files after it); rosbags
writes `metadata.yaml` when the bag is closed, after the storage file, and the directory
is renamed into place after that: a bag with metadata is always complete.

The checks come first, before any work: an output equal to an input (or inside an input
bag, or containing one) is refused always; an existing output is refused unless `force`, and
a directory is replaced only if it is a bag (or empty), never any other directory.
"""
import errno
import os
import shutil
import uuid
from contextlib import contextmanager
from pathlib import Path

KINDS = ('file', 'dir')


class OutputError(ValueError):
    """An output that must not or could not be written (one line, for the user)."""


def _resolved(path) -> Path:
    return Path(os.path.abspath(os.path.realpath(path)))


def _overlaps(a: Path, b: Path) -> bool:
    """Whether the two paths are the same, or one lies inside the other."""
    return a == b or a in b.parents or b in a.parents


def check_output(target, inputs=(), force: bool = False, kind: str = 'file') -> Path:
    """The target as a Path, or OutputError saying why it may not be written."""
    if kind not in KINDS:
        raise ValueError(f'kind must be one of {KINDS}, got {kind!r}')
    target = Path(target)
    where = _resolved(target)
    for source in inputs:
        if source is None or str(source) == '':
            continue
        source_path = _resolved(source)
        same = _overlaps(where, source_path)
        try:
            same = same or (target.exists() and os.path.samefile(target, source))
        except OSError:
            pass
        if same:
            raise OutputError(f'{target}: is (or holds, or lies inside) the input {source}; '
                              'refusing to write over an input')
    if not target.name or target.name in ('.', '..'):
        raise OutputError(f'{target}: not a file name to write to')
    parent = target.parent if str(target.parent) else Path('.')
    if not parent.is_dir():
        raise OutputError(f'{target}: {parent} ' + ('is not a directory' if parent.exists() else 'does not exist'))
    if target.is_symlink() or target.exists():
        if kind == 'file' and target.is_dir() and not target.is_symlink():
            raise OutputError(f'{target}: is a directory; name a file to write')
        if kind == 'dir' and not target.is_dir():
            raise OutputError(f'{target}: exists and is not a directory (a bag is a directory)')
        if kind == 'dir' and not _is_bag_or_empty(target):
            raise OutputError(f'{target}: exists and is not a bag; refusing to replace it, even with --force')
        if not force:
            raise OutputError(f'{target}: already exists; use --force to replace it')
    if not os.access(parent, os.W_OK):
        raise OutputError(f'{target}: directory {parent} is not writable')
    return target


BAG_FILES = ('metadata.yaml', '*.mcap', '*.db3', '*.mcap.zstd')


def _is_bag_or_empty(path: Path) -> bool:
    """Only a bag (its metadata and storage files) or nothing: what --force may replace."""
    entries = list(path.iterdir())
    return not entries or ((path / 'metadata.yaml').is_file() and all(
        entry.is_file() and any(entry.match(pattern) for pattern in BAG_FILES) for entry in entries))


def _fsync_path(path: Path):
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_tree(path: Path):
    if path.is_dir():
        for child in sorted(path.rglob('*')):
            if child.is_file():
                _fsync_path(child)
    else:
        _fsync_path(path)
    _fsync_path(path.parent)


def _remove(path: Path):
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        try:
            path.unlink()
        except FileNotFoundError:
            pass


def _describe(exc: OSError) -> str:
    if exc.errno in (errno.ENOSPC, errno.EDQUOT):
        return 'no space left on the device'
    if exc.errno == errno.EFBIG:
        return 'file too large for the device or the process limit'
    return exc.strerror or str(exc)


@contextmanager
def atomic_output(target, inputs=(), force: bool = False, kind: str = 'file'):
    """Yield a temporary path beside `target`; rename it onto `target` when the block ends
    normally. On any exception the temporary goes and `target` is untouched: an OSError
    becomes OutputError (saying nothing was written), anything else (KeyboardInterrupt, a
    user error) propagates as it is."""
    target = check_output(target, inputs, force, kind)
    staging = target.parent / f'.{target.name}.partial-{uuid.uuid4().hex[:12]}'
    if kind == 'dir':
        try:
            staging.mkdir()
        except OSError as exc:
            raise OutputError(f'{target}: cannot write ({_describe(exc)}); nothing written') from exc
        work = staging / target.name
    else:
        work = staging
    try:
        yield work
        if not work.exists():
            raise OutputError(f'{target}: the writer produced nothing; nothing written')
        _fsync_tree(work)
        _install(work, target)
    except OSError as exc:
        raise OutputError(f'{target}: cannot write ({_describe(exc)}); nothing written') from exc
    finally:
        _remove(staging)


def _install(work: Path, target: Path):
    """Rename `work` onto `target`; an existing target (a --force) goes only after."""
    if work.is_dir() and target.exists():
        # a directory cannot be renamed over a non-empty one: move the old aside first
        old = target.parent / f'.{target.name}.old-{uuid.uuid4().hex[:12]}'
        os.rename(target, old)
        try:
            os.rename(work, target)
        except OSError:
            os.rename(old, target)
            raise
        _remove(old)
    else:
        os.replace(work, target)
    _fsync_path(target.parent)
