from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'phri_gripper'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(include=[
        'compliance_controller', 'compliance_controller.*',
        'grip_controller', 'grip_controller.*',
        'msg_conventions', 'msg_conventions.*',
        'gripper_model', 'gripper_model.*',
        'force_estimator', 'force_estimator.*',
        'phri_tools', 'phri_tools.*',
        'phri_live', 'phri_live.*',
        'gripper_driver', 'gripper_driver.*',
        'arm_sim', 'arm_sim.*',
        'gripper_view', 'gripper_view.*',
    ]),
    # each node's parameter spec (msg_conventions.params), read beside its package
    package_data={'': ['parameters.yaml']},
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/config', glob('config/*.yaml')),
        (f'share/{PACKAGE}/config/grippers', glob('config/grippers/*.yaml')),
        (f'share/{PACKAGE}/config/servo', glob('config/servo/*.yaml')),
        (f'share/{PACKAGE}/config/foxglove', glob('config/foxglove/*.json')),
        (f'share/{PACKAGE}/config/rviz', glob('config/rviz/*.rviz')),
        (f'share/{PACKAGE}/urdf', glob('urdf/*.xacro')),
        (f'share/{PACKAGE}/launch', glob('launch/*.launch.py')),
        (f'share/{PACKAGE}/config/sros2', glob('config/sros2/*.xml')),
        (f'share/{PACKAGE}/models', glob('models/*.npz')),
        (f'share/{PACKAGE}/firmware/phri_frame', glob('firmware/phri_frame/*.[ch]')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='phri_gripper developers',
    maintainer_email='phri-gripper@example.org',
    description='Proprioceptive interaction-wrench estimation for an underactuated pHRI gripper',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'force_estimator = force_estimator.node:main',
            'gripper_driver = gripper_driver.node:main',
            'gripper_pipeline = phri_live.pipeline:main',
            'phri = phri_live.cli:main',
            'compliance_controller = compliance_controller.node:main',
            'grip_controller = grip_controller.node:main',
            'arm_sim = arm_sim.node:main',
            'gripper_view = gripper_view.node:main',
        ],
    },
)
