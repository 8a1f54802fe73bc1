"""The two installs the interface contract promises: `pip install .` and `colcon build`.

Both build a copy of the checkout in a temporary directory, so the checkout gets no
build/ or egg-info litter. Each takes some seconds; both stay in the default run.
"""

import os
from pathlib import Path
import shutil
import subprocess
import sys
import sysconfig

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGE = 'lwa4_posture_control'
EXECUTABLES = ['sim_arm', 'posture_controller', 'human_publisher', 'recorder',
               'foxglove_server', 'lwa4']
SHARE_FOLDERS = ['urdf', 'config', 'launch']
TIMEOUT_S = 120
NOT_SOURCE = shutil.ignore_patterns(
    '.venv', '.git', 'build', 'install', 'log', 'out', '__pycache__', '*.egg-info',
    '.pytest_cache', '.hypothesis')


def _run(command, cwd, env=None):
    """Run `command`; on failure or timeout, fail showing everything it printed."""
    try:
        result = subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True,
                                timeout=TIMEOUT_S, stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired as expired:
        pytest.fail(f'timed out after {TIMEOUT_S} s: {command}\n'
                    f'stdout:\n{expired.stdout}\nstderr:\n{expired.stderr}')
    if result.returncode != 0:
        pytest.fail(f'exit {result.returncode}: {command}\n'
                    f'stdout:\n{result.stdout}\nstderr:\n{result.stderr}')
    return result


def _clean_env():
    """The environment without a sourced ROS workspace, so only the install under test counts."""
    env = {key: value for key, value in os.environ.items()
           if key not in ('AMENT_PREFIX_PATH', 'COLCON_PREFIX_PATH', 'PYTHONPATH',
                          'VIRTUAL_ENV', 'PYTHONHOME')}
    env['PIP_DISABLE_PIP_VERSION_CHECK'] = '1'
    return env


def _source_copy(destination):
    shutil.copytree(REPO, destination, ignore=NOT_SOURCE)
    return destination


def _missing(paths):
    return [str(path) for path in paths if not path.exists()]


def test_pip_install_into_a_fresh_venv(tmp_path):
    venv = tmp_path / 'venv'
    _run([sys.executable, '-m', 'venv', '--without-pip', str(venv)], cwd=tmp_path)
    new_python = venv / 'bin' / 'python'
    new_purelib = Path(_run([str(new_python), '-c',
                             'import sysconfig; print(sysconfig.get_paths()["purelib"])'],
                            cwd=tmp_path).stdout.strip())
    # Borrow pip, setuptools and the heavy dependencies from the running venv instead of
    # downloading them; addsitedir also runs that venv's own .pth files (cmeel, ...).
    borrowed = sysconfig.get_paths()['purelib']
    (new_purelib / 'borrowed_site.pth').write_text(
        f'import site; site.addsitedir({borrowed!r})\n')

    source = _source_copy(tmp_path / 'src')
    env = _clean_env()
    _run([str(new_python), '-m', 'pip', 'install', '--no-deps', '--no-build-isolation',
          '--no-index', str(source)], cwd=tmp_path, env=env)

    share = venv / 'share' / PACKAGE
    expected = [venv / 'bin' / name for name in EXECUTABLES] + [
        share / 'urdf' / 'lwa4d.urdf',
        share / 'package.xml',
        share / 'config' / 'robots' / 'lwa4d.yaml',
        share / 'config' / 'pfl_bench' / 'panda' / 'handover_head_nearby.yaml',   # the other arms' suites
        venv / 'share' / 'ament_index' / 'resource_index' / 'packages' / PACKAGE,
    ]
    assert not _missing(expected), f'missing after pip install: {_missing(expected)}'

    outside = tmp_path / 'elsewhere'
    outside.mkdir()
    located = _run([str(new_python), '-c',
                    'from lwa4_posture_control import resources; print(resources.urdf_path())'],
                   cwd=outside, env=env).stdout.strip()
    assert Path(located) == share / 'urdf' / 'lwa4d.urdf'
    # the default robot resolves to the installed description and the installed URDF
    robot = _run([str(new_python), '-c',
                  'from lwa4_posture_control.core.robot.description import load_robot; '
                  'r = load_robot(); print(r.source); print(r.model_file)'],
                 cwd=outside, env=env).stdout.split()
    assert [Path(p) for p in robot] == [share / 'config' / 'robots' / 'lwa4d.yaml',
                                        share / 'urdf' / 'lwa4d.urdf']


def test_colcon_build_gives_the_ros_layout(tmp_path):
    pytest.importorskip('colcon_core', reason='colcon is not installed '
                                              '(pip install colcon-common-extensions)')
    _source_copy(tmp_path / 'src' / PACKAGE)
    install = tmp_path / 'install'
    _run([sys.executable, '-m', 'colcon', '--log-base', str(tmp_path / 'log'), 'build',
          '--base-paths', str(tmp_path / 'src'),
          '--build-base', str(tmp_path / 'build'),
          '--install-base', str(install),
          '--event-handlers', 'console_direct-', 'console_cohesion+'],
         cwd=tmp_path, env=_clean_env())

    prefix = install / PACKAGE
    share = prefix / 'share' / PACKAGE
    expected = [prefix / 'lib' / PACKAGE / name for name in EXECUTABLES] + [
        prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / PACKAGE,
        share / 'package.xml',
        share / 'urdf' / 'lwa4d.urdf',
    ] + [share / folder for folder in SHARE_FOLDERS]
    assert not _missing(expected), f'missing after colcon build: {_missing(expected)}'
