"""Which fast tests `make mutation` runs against the mutants of each core module.

mutmut runs, for a mutant, the tests that reached the mutated function in its stats run;
conftest narrows those to this module's own fast tests here, so that the whole run fits
its 20 minutes (a mutant none of them kills counts as surviving, not as killed). Keys are
module names; the longest matching prefix applies. Values are pytest node-id prefixes.
"""
REAL_BAGS_EQUALITY = 'test/estimator/test_real_bags.py::test_analytical_lands_where_the_authors_did'
SIM = 'test/driver/test_sim_physics.py::'
ESTIMATOR_SAFETY = 'test/estimator/test_estimator_safety.py::'

TESTS_FOR_MODULE = {
    'gripper_model.description': ['test/model/test_descriptions.py'],
    'gripper_model.kinematics': ['test/model/test_kinematics.py', 'test/estimator/test_analytical.py'],
    'force_estimator.analytical': ['test/estimator/test_analytical.py', f'{REAL_BAGS_EQUALITY}[interT1]',
                                   f'{REAL_BAGS_EQUALITY}[complY1]'],
    'force_estimator.estimator': ['test/estimator/test_estimator.py',
                                  f'{ESTIMATOR_SAFETY}test_tare_is_refused_with_the_hand_open',
                                  f'{ESTIMATOR_SAFETY}test_tare_of_a_still_grasp_within_the_bound_is_taken'],
    'force_estimator.features': ['test/estimator/test_features.py', 'test/estimator/test_learned_model.py'],
    'force_estimator.learned': ['test/estimator/test_learned_model.py'],
    'force_estimator.filters': ['test/estimator/test_filters.py'],
    'force_estimator.limb_pose': [f'test/estimator/test_limb_pose.py::test_{name}' for name in (
        'a_centred', 'a_known_displacement', 'one_sample_at_a_time', 'no_pose_unless')],
    # (not the 2-finger SVR of the servos: each SVR mutant refits it, past mutmut's time limit)
    'force_estimator.regressors': ['test/estimator/test_regressors.py', *(
        f'test/estimator/test_learned_model.py::test_{name}' for name in (
            'model_file', 'loaded_model', 'every_kind', 'a_model_for', 'a_pickle'))],
    'gripper_driver.protocols': ['test/driver/test_driver_protocol_wire.py', 'test/driver/test_driver_protocols.py'],
    'gripper_driver.protocols.drops': ['test/driver/test_driver_drops.py', 'test/driver/test_driver_protocols.py'],
    'gripper_driver.link': ['test/driver/test_driver_link_stamps.py', 'test/driver/test_driver_link_contract.py',
                            'test/driver/test_driver_link.py',
                            'test/driver/test_driver_bad_input.py::test_a_failing_reader_is_reported_and_restarted'],
    'gripper_driver.sim.profiles': ['test/driver/test_sim_profiles.py'],
    'gripper_driver.sim.devices': ['test/driver/test_sim_devices.py', f'{SIM}test_realism'],
    'gripper_driver.sim': [
        f'{SIM}test_ideal_simulation_is_recovered_by_the_analytical_model[push_x]',
        f'{SIM}test_ideal_simulation_is_recovered_by_the_analytical_model[twist]',
        f'{SIM}test_equilibrium_of_every_body_in_the_compliant_gripper[full]',
        f'{SIM}test_equilibrium_and_five_bar_of_the_rigid_gripper[push_x]',
        f'{SIM}test_realism', f'{SIM}test_the_default_profile_is_hold', f'{SIM}test_the_first_step',
        f'{SIM}test_a_sample_is_stamped',
        f'{SIM}test_grip', f'{SIM}test_gripper_offset', f'{SIM}test_a_push',
        f'{SIM}test_bad_step', f'{SIM}test_the_servo_dynamics', f'{SIM}test_with_servo_dynamics',
        *(f'test/driver/test_sim_slip.py::test_{name}' for name in (
            'a_pull_free_slides', 'a_pull_beyond_the_grasp', 'a_lost_grasp', 'grip_torque'))],
    'compliance_controller': ['test/controller/test_controller_law.py', 'test/controller/test_controller_deadband.py',
                              'test/controller/test_controller_safety.py', 'test/controller/test_hand_guiding.py'],
    'compliance_controller.arm': ['test/controller/test_hand_guiding.py'],
    'grip_controller.regulator': ['test/controller/test_grip_regulator.py'],
    'phri_tools.metrics': ['test/tools/test_metrics.py'],
}


def tests_for_mutant(mutant: str) -> list[str]:
    """The node-id prefixes for a mutmut mutant name (module.function__mutmut_N)."""
    matches = [m for m in TESTS_FOR_MODULE if mutant == m or mutant.startswith(m + '.')]
    return TESTS_FOR_MODULE[max(matches, key=len)] if matches else []
