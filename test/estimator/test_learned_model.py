"""Trained models: files that are data, the same numbers offline and online, clear errors."""
import dataclasses
import json
import pickle
import subprocess
import sys

import numpy as np
import pytest

from force_estimator.learned import ModelFileError, load_model, save_model
from force_estimator.training import fit
from gripper_model.description import load_description
from msg_conventions import names
from phri_live.replay import Replayer, joint_state_messages
from phri_tools.offline import estimate_bag
from phri_tools.recordings import load_recordings
from test.support.paths import REAL_BAGS, REPO
from test.support.rosutil import NodeProcess

FOUR = load_description('taislab_4f_compliant')


@pytest.fixture(scope='module')
def hybrid_file(tmp_path_factory):
    recordings = load_recordings([REAL_BAGS / 'interY1', REAL_BAGS / 'interT1'], FOUR)
    model = fit(recordings, FOUR, 'hybrid')
    path = tmp_path_factory.mktemp('models') / 'hybrid.npz'
    save_model(path, model, {'training': model.training})
    return path, model


def test_model_file_is_plain_arrays_with_a_json_header(hybrid_file):
    path, _ = hybrid_file
    with np.load(path, allow_pickle=False) as data:        # loads without unpickling anything
        assert all(data[k].dtype != object for k in data.files)
        header = json.loads(str(data['header']))
        linear_columns = data['linear_columns'].tolist()
    assert header['gripper'] == 'taislab_4f_compliant' and header['method'] == 'hybrid'
    start = header['features'].index('analytical_force_x')
    assert header['features'][start:start + 3] == ['analytical_force_x', 'analytical_force_z', 'analytical_torque_z']
    assert 'analytical_force_x_average_2s' in header['features']
    assert header['units']['torque_z'] == 'N·m' and 'scikit-learn' in header['libraries']
    assert header['training']['recordings'] == ['interY1', 'interT1']
    assert header['linear_stage'] is True
    linear_inputs = [header['features'][j] for j in linear_columns]
    assert linear_inputs and all(name.startswith('analytical_') for name in linear_inputs)


def test_loaded_model_predicts_like_the_trained_one_offline_and_online(hybrid_file):
    path, trained = hybrid_file
    loaded = load_model(path, FOUR)
    bag = estimate_bag(REAL_BAGS / 'complT1', FOUR)       # a recording it never saw
    offline = loaded.predict_batch(bag.bag.joints)
    np.testing.assert_array_equal(offline, trained.predict_batch(bag.bag.joints))
    stream = loaded.stream()
    online = np.array([stream.step(sample) for sample in bag.bag.joints])
    np.testing.assert_allclose(online, offline, rtol=0, atol=1e-12)
    grasping = np.abs(offline).sum(axis=1) > 0
    assert grasping.sum() > 1500 and not np.abs(offline[~grasping]).any()   # zero outside a grasp


@pytest.mark.parametrize('method, regressor', [('hybrid', 'forest'), ('hybrid', 'svr'), ('learned', 'linear')])
def test_every_kind_of_model_file_runs_like_the_trained_model(method, regressor, tmp_path):
    recordings = load_recordings([REAL_BAGS / 'interY2', REAL_BAGS / 'interT3'], FOUR)
    trained = fit(recordings, FOUR, method, regressor)
    path = save_model(tmp_path / f'{method}_{regressor}.npz', trained)
    loaded = load_model(path, FOUR)
    assert loaded.header['regressor'] == trained.regressor_kind and trained.training['regressor'] == regressor
    assert (loaded.linear is not None) == (method == 'hybrid' or regressor == 'linear')
    joints = estimate_bag(REAL_BAGS / 'interZ1', FOUR).bag.joints
    offline = loaded.predict_batch(joints)
    np.testing.assert_array_equal(offline, trained.predict_batch(joints))
    stream = loaded.stream()
    np.testing.assert_allclose([stream.step(sample) for sample in joints], offline, rtol=0, atol=1e-9)


def test_the_shipped_hybrid_is_what_make_models_trains_from_the_real_recordings():
    shipped = load_model(REPO / 'models' / 'taislab_4f_compliant_hybrid.npz', FOUR)
    recordings = load_recordings(sorted(REAL_BAGS.glob('*/')), FOUR)
    assert shipped.header['training']['recordings'] == [r.name for r in recordings]
    fresh = fit(recordings, FOUR, 'hybrid')
    assert shipped.regressor_kind == fresh.regressor_kind == 'linear'
    # Same recordings, same code: the same model, up to the last bits of the linear algebra.
    joints = recordings[0].joints
    np.testing.assert_allclose(shipped.predict_batch(joints), fresh.predict_batch(joints), rtol=0, atol=1e-9)


def test_a_model_for_another_gripper_or_layout_is_refused(hybrid_file, tmp_path):
    path, _ = hybrid_file
    with pytest.raises(ModelFileError, match="made for gripper 'taislab_4f_compliant', not 'uma_2f_rigid'"):
        load_model(path, load_description('uma_2f_rigid'))
    stiffer = dataclasses.replace(FOUR, elastic_link=dataclasses.replace(FOUR.elastic_link, stiffness=700.0))
    with pytest.raises(ModelFileError, match='parameters changed'):
        load_model(path, stiffer)
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    header = json.loads(str(arrays['header']))
    header['features'] = header['features'][::-1]
    arrays['header'] = np.array(json.dumps(header))
    tampered = tmp_path / 'tampered.npz'
    np.savez(tampered, **arrays)
    with pytest.raises(ModelFileError, match='feature layout'):
        load_model(tampered, FOUR)
    arrays['header'] = np.array(json.dumps({**header, 'features': header['features'][::-1]}))
    arrays['linear_columns'] = arrays['linear_columns'] + len(header['features'])
    np.savez(tampered, **arrays)
    with pytest.raises(ModelFileError, match="array 'linear_columns': index .* outside"):
        load_model(tampered, FOUR)
    arrays['linear_columns'] = arrays['linear_columns'] - len(header['features'])
    del arrays['linear_coef']
    np.savez(tampered, **arrays)
    with pytest.raises(ModelFileError, match="incomplete model file, 'linear_coef'"):
        load_model(tampered, FOUR)


def _changed_descriptions():
    """FOUR with one thing changed that changes what the features mean, each in turn."""
    g, layout = FOUR.geometry, list(FOUR.layout)
    swapped = dataclasses.replace(layout[0], side=-layout[0].side)
    moved = dataclasses.replace(layout[3], y=layout[3].y + 0.005)
    return {
        'contact threshold': dataclasses.replace(FOUR, contact_threshold=FOUR.contact_threshold + 0.005),
        'layout side': dataclasses.replace(FOUR, layout=(swapped, *layout[1:])),
        'layout position': dataclasses.replace(FOUR, layout=(*layout[:3], moved)),
        'geometry': dataclasses.replace(FOUR, geometry=dataclasses.replace(g, psi=g.psi + 0.01)),
        'return spring': dataclasses.replace(
            FOUR, return_spring=dataclasses.replace(FOUR.return_spring, stiffness=FOUR.return_spring.stiffness + 1)),
        'elastic link rest': dataclasses.replace(
            FOUR, elastic_link=dataclasses.replace(FOUR.elastic_link, rest_length=0.058)),
        'finger type': dataclasses.replace(FOUR, finger_type='rigid'),
        'measured joints': dataclasses.replace(FOUR, measured_joints=('actuator', 'distal')),
    }


@pytest.mark.parametrize('change', sorted(_changed_descriptions()))
def test_a_model_for_a_changed_description_is_refused_whatever_changed(hybrid_file, change):
    # Each of these moves the analytical features the model was trained on: the contact
    # threshold decides which fingers count, the layout the sign and lever of each finger.
    path, _ = hybrid_file
    with pytest.raises(ModelFileError, match='parameters changed'):
        load_model(path, _changed_descriptions()[change])


def test_a_pickle_or_foreign_file_is_refused_without_running_it(tmp_path):
    class Boom:
        def __reduce__(self):
            return (open, (str(tmp_path / 'pwned'), 'w'))
    evil = tmp_path / 'evil.npz'
    evil.write_bytes(pickle.dumps(Boom()))
    with pytest.raises(ModelFileError, match='not a phri_gripper model file'):
        load_model(evil, FOUR)
    assert not (tmp_path / 'pwned').exists()
    foreign = tmp_path / 'foreign.npz'
    np.savez(foreign, weights=np.zeros(3))
    with pytest.raises(ModelFileError, match='no readable header'):
        load_model(foreign, FOUR)


def test_phri_train_then_the_node_runs_the_hybrid_like_phri_estimate(tmp_path):
    model = tmp_path / 'hybrid.npz'
    train = subprocess.run([sys.executable, '-m', 'phri_live.cli', 'train', '--method', 'hybrid',
                            '--output', str(model), str(REAL_BAGS / 'interY2'), str(REAL_BAGS / 'interT2')],
                           cwd=REPO, capture_output=True, text=True, timeout=300)
    assert train.returncode == 0, train.stderr
    bag = REAL_BAGS / 'complY1'
    offline = estimate_bag(bag, FOUR, 'hybrid', str(model))
    with NodeProcess('force_estimator.node', {'method': 'hybrid', 'model_path': str(model)}) as proc:
        assert proc.wait_for_output('by the hybrid method'), proc.text()
        with Replayer() as replayer:
            assert replayer.wait_for_estimator()
            result = replayer.replay(joint_state_messages(bag), speed=0.0)
        assert proc.stop() == 0, proc.text()
    online = np.array([result.wrenches[s][:3] for s in offline.bag.stamps_ns])
    np.testing.assert_allclose(online, offline.wrench, rtol=0, atol=1e-9)
    assert names.DEFAULT_FRAME == next(iter(result.wrenches.values()))[3]


# -- a 2-finger SVR model that reads the servos ------------------------------------------------
TWO = load_description('uma_2f_rigid')


@pytest.fixture(scope='module')
def servo_svr(tmp_path_factory):
    from force_estimator.training import Recording
    from gripper_driver.sim.simulator import Realism
    from phri_tools.synth import simulate
    runs = [simulate(TWO, profile, seed, Realism.full(), 3.0, 50.0)
            for profile, seed in (('cross', 21), ('circle', 22))]
    recordings = [Recording(f'r{k}', r.joints, r.current, r.pwm, r.wrench, None, r.stamps_ns)
                  for k, r in enumerate(runs)]
    trained = fit(recordings, TWO, 'learned', 'svr')
    path = save_model(tmp_path_factory.mktemp('svr') / 'svr_2f.npz', trained)
    return trained, load_model(path, TWO), runs


def test_an_svr_model_of_the_servos_saves_loads_and_runs_like_the_trained_one(servo_svr):
    trained, loaded, runs = servo_svr
    assert loaded.needs_actuators and loaded.regressor_kind == trained.regressor_kind
    assert loaded.joint_roles == trained.joint_roles == ('actuator', 'distal')   # what it reads
    import sklearn
    assert loaded.header['libraries'] == {'numpy': np.__version__, 'scikit-learn': sklearn.__version__}
    run = runs[0]
    offline = loaded.predict_batch(run.joints, run.current, run.pwm)
    np.testing.assert_array_equal(offline, trained.predict_batch(run.joints, run.current, run.pwm))
    stream = loaded.stream()
    online = [stream.step(j, c, p) for j, c, p in zip(run.joints, run.current, run.pwm)]
    np.testing.assert_allclose(online, offline, rtol=0, atol=1e-9)
    # It learned what it was trained on: in the grasp, on each force axis it was fitted to,
    # it does better than the constant a model that learned nothing would give (its error
    # below the spread of the truth).
    grasp = np.abs(offline).sum(axis=1) > 0
    assert grasp.sum() > 50
    for axis in range(2):
        truth = run.wrench[grasp, axis]
        error = offline[grasp, axis] - truth
        assert np.sqrt(np.mean(error ** 2)) < truth.std(), axis
    # and it reads the servos: other currents, another wrench
    other = loaded.predict_batch(run.joints, run.current * 0.5, run.pwm)
    assert np.abs(other - offline).max() > 1e-3
