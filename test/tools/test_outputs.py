"""Outputs are whole or absent: never half-written, never silently replaced, never an input.

The tools run as the user runs them (the installed `phri`, in its own process); a full disk
is a real file-size limit on that process (RLIMIT_FSIZE: writes past it fail with EFBIG),
Ctrl-C a real SIGINT while the output is being written.
"""
import hashlib
import sys
from pathlib import Path

import pytest
from rosbags.rosbag2 import Reader

from phri_tools.atomic import OutputError, atomic_output
from test.support import hostile
from test.support.paths import REAL_BAGS

BAG = REAL_BAGS / 'interT1'
PHRI = [Path(sys.executable).parent / 'phri']    # the venv's console script, as installed


def phri(*args, **options) -> hostile.Run:
    return hostile.run([*PHRI, *args], **options)


def digest(path: Path) -> str:
    files = sorted(p for p in Path(path).rglob('*') if p.is_file()) if Path(path).is_dir() else [Path(path)]
    return hashlib.sha256(b''.join(f.name.encode() + f.read_bytes() for f in files)).hexdigest()


def assert_one_line_error(result: hostile.Run, *needles: str, code: int = 2):
    assert result.returncode == code, result.output
    assert 'Traceback' not in result.output, result.output
    lines = result.error_lines()
    assert len(lines) == 1, lines
    for needle in needles:
        assert needle in lines[0], lines[0]


def bag_messages(path) -> int:
    with Reader(path) as reader:
        return reader.message_count


@pytest.fixture(scope='module')
def model(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp('model') / 'hybrid.npz'
    result = phri('train', '--method', 'hybrid', '--output', path, BAG)
    assert result.returncode == 0, result.output
    return path


def test_an_existing_output_is_refused_unless_forced(tmp_path):
    out = tmp_path / 'out'
    assert phri('synth', '--duration', '1', out).returncode == 0
    before = digest(out)
    assert_one_line_error(phri('estimate', BAG, out), 'already exists', '--force')
    assert digest(out) == before
    result = phri('estimate', '--force', BAG, out)
    assert result.returncode == 0, result.output
    assert bag_messages(out) == bag_messages(BAG) + 3932      # every sample got its wrench
    assert hostile.partial_outputs(tmp_path) == []


def test_force_replaces_a_bag_but_no_other_directory(tmp_path):
    (tmp_path / 'keep.txt').write_text('mine')
    assert_one_line_error(phri('estimate', '--force', BAG, tmp_path), 'not a bag')
    assert (tmp_path / 'keep.txt').read_text() == 'mine'


@pytest.mark.parametrize('output', ['{bag}', '{bag}/interT1_0.mcap', '{bag}/metadata.yaml', '{bag}/..'])
def test_an_output_equal_to_or_inside_an_input_is_refused_even_forced(tmp_path, output):
    before = digest(BAG)
    target = output.format(bag=BAG)
    assert_one_line_error(phri('train', '--force', '--output', target, BAG), 'input')
    assert_one_line_error(phri('estimate', '--force', BAG, target), 'input')
    assert digest(BAG) == before


@pytest.mark.parametrize('setup, args, needle', [
    (lambda d: None, ['train', '--output', '{d}', BAG], 'is a directory'),
    (lambda d: (d / 'file').write_text(''), ['train', '--output', '{d}/file/model.npz', BAG], 'not a directory'),
    (lambda d: None, ['train', '--output', '{d}/missing/model.npz', BAG], 'does not exist'),
    (lambda d: None, ['evaluate', '--plot', '{d}/plot.xyz', BAG], 'png, pdf, svg'),
    (lambda d: (d / 'bag').mkdir(), ['synth', '--duration', '1', '{d}/bag'], 'already exists'),
    (lambda d: (d / 'bag').write_text(''), ['synth', '--force', '--duration', '1', '{d}/bag'], 'not a directory'),
])
def test_an_unwritable_output_is_one_line_before_any_work(tmp_path, setup, args, needle):
    setup(tmp_path)
    result = phri(*[str(a).format(d=tmp_path) for a in args])
    assert_one_line_error(result, needle)
    assert result.seconds < 30


def test_a_full_disk_leaves_the_old_model_and_no_partial_file(tmp_path, model):
    target = tmp_path / 'model.npz'
    target.write_bytes(model.read_bytes())
    before = digest(target)
    result = phri('train', '--force', '--method', 'hybrid', '--regressor', 'forest', '--output', target,
                  BAG, max_file_bytes=4096)
    assert_one_line_error(result, 'nothing written')
    assert digest(target) == before
    assert hostile.partial_outputs(tmp_path) == []
    assert phri('estimate', '--method', 'hybrid', '--model', target, BAG, tmp_path / 'ok').returncode == 0


def test_a_full_disk_during_estimate_leaves_no_bag(tmp_path):
    out = tmp_path / 'out'
    assert_one_line_error(phri('estimate', BAG, out, max_file_bytes=64 * 1024), 'nothing written')
    assert not out.exists() and hostile.partial_outputs(tmp_path) == []


@pytest.fixture(scope='module')
def long_bag(tmp_path_factory) -> Path:
    """interT1's joint_states 45 times over: its output takes about 3 s to write."""
    path = tmp_path_factory.mktemp('long') / 'long'
    hostile.repeat_joint_states(BAG, path, times=45)
    return path


def test_ctrl_c_while_writing_leaves_nothing_and_a_rerun_works(tmp_path, long_bag):
    out = tmp_path / 'out'
    result = phri('estimate', long_bag, out, interrupt_when_file=tmp_path / '.*.partial-*')
    assert_one_line_error(result, 'interrupted', 'no output', code=130)
    assert not out.exists() and hostile.partial_outputs(tmp_path) == []
    assert phri('estimate', long_bag, out).returncode == 0
    assert bag_messages(out) == 2 * bag_messages(long_bag)


@pytest.mark.parametrize('make, needle', [
    (lambda d: (d / 'x').mkdir() or (d / 'x'), 'no metadata.yaml'),
    (lambda d: hostile.corrupt_middle(BAG, d / 'x'), 'damaged bag'),
    (lambda d: BAG / 'metadata.yaml', 'not a readable rosbag2 bag'),
    (lambda d: hostile.metadata_alias_bomb(BAG, d / 'x'), 'aliases'),
    (lambda d: d / 'absent', 'no such bag'),
])
def test_an_unreadable_bag_is_one_line(tmp_path, make, needle):
    bag = make(tmp_path)
    assert_one_line_error(phri('evaluate', bag), needle)
    assert_one_line_error(phri('estimate', bag, tmp_path / 'out'), needle)
    assert not (tmp_path / 'out').exists()


def test_atomic_output_keeps_the_target_on_any_exception(tmp_path):
    target = tmp_path / 'file'
    target.write_text('old')
    for error in (KeyboardInterrupt, RuntimeError):
        with pytest.raises(error):
            with atomic_output(target, force=True) as staging:
                staging.write_text('half')
                raise error
        assert target.read_text() == 'old' and hostile.partial_outputs(tmp_path) == []
    with atomic_output(target, force=True) as staging:
        staging.write_text('new')
    assert target.read_text() == 'new'
    with pytest.raises(OutputError, match='produced nothing'):
        with atomic_output(tmp_path / 'other'):
            pass
    assert not (tmp_path / 'other').exists()
