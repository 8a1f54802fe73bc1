"""Install script for lwa4_posture_control (ament_python; also a plain pip package)."""

from glob import glob
import os

from setuptools import find_packages, setup

PACKAGE_NAME = 'lwa4_posture_control'
SHARE = os.path.join('share', PACKAGE_NAME)


def _files_in(folder):
    """Every regular, non-hidden file directly in `folder`, so new files are picked up."""
    return sorted(path for path in glob(os.path.join(folder, '*')) if os.path.isfile(path))


setup(
    name=PACKAGE_NAME,
    version='0.1.0',
    description='Null-space posture control of a 7-DoF SCHUNK LWA4D arm that reduces '
                'the static force it can exert toward a person.',
    license='Apache-2.0',
    maintainer='lwa4_posture_control developers',
    maintainer_email='dev@example.com',
    packages=find_packages(exclude=['test*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE_NAME]),
        (SHARE, ['package.xml']),
        (os.path.join(SHARE, 'urdf'), _files_in('urdf')),
        (os.path.join(SHARE, 'config'), _files_in('config')),
        (os.path.join(SHARE, 'config', 'pfl_bench'), _files_in(os.path.join('config', 'pfl_bench'))),
        # the other arms' suites, config/pfl_bench/<robot>/ (lwa4 pfl-bench --robot NAME)
        *[(os.path.join(SHARE, folder), _files_in(folder))
          for folder in sorted(os.path.normpath(d) for d in glob(os.path.join('config', 'pfl_bench', '*', '')))],
        (os.path.join(SHARE, 'config', 'robots'), _files_in(os.path.join('config', 'robots'))),
        (os.path.join(SHARE, 'launch'), _files_in('launch')),
    ],
    # PyPI names, for `pip install .` without ROS. A colcon (ament_python) build does not
    # resolve these: there rclpy and the messages come from the ROS installation.
    install_requires=[
        'ros-jazzy-rclpy[fastrtps]',
        'ros-jazzy-common-interfaces',
        'pin',
        'numpy',
        'numba',
        'mcap',
        'mcap-ros2-support',
        'rosbags',
        'matplotlib',
        'pillow',
        'pyyaml',
        'dask[distributed]',   # lwa4 sweep: the engine (LocalCluster or a remote scheduler)
        'pyarrow',             # lwa4 sweep: results.parquet
        'bokeh>=3.1',          # lwa4 sweep: the Dask dashboard (distributed serves none without it)
        'foxglove-sdk',
    ],
    extras_require={
        # scipy: the independent LP (linprog) that F_clamp is tested against
        'test': ['pytest', 'pytest-xdist', 'hypothesis', 'colcon-common-extensions', 'websockets', 'protobuf', 'scipy'],
        # lwa4 validate-contact: simulated collisions (MuJoCo's API changes between releases)
        'validation': ['mujoco==4.2.0'],
        # --robot panda | ur5: the models of Pinocchio's robot set (config/robots/*.yaml)
        'robots': ['example-robot-data==6.0.0'],
    },
    python_requires='>=3.11',
    zip_safe=False,
    entry_points={
        'console_scripts': [
            'sim_arm = lwa4_posture_control.nodes.sim_arm:main',
            'posture_controller = lwa4_posture_control.nodes.posture_controller:main',
            'human_publisher = lwa4_posture_control.nodes.human_publisher:main',
            'recorder = lwa4_posture_control.nodes.recorder:main',
            'foxglove_server = lwa4_posture_control.nodes.foxglove_server:main',
            'lwa4 = lwa4_posture_control.app.cli:main',
        ],
    },
)
