"""Where the package's data files (URDF, config, launch files) are, however it was installed.

Places searched, in order, for each file:

1. the source checkout, when this module itself runs from one (the repository root,
   two levels above this file, recognised by its package.xml): there the files beside
   the code are the ones that match it, while a copy installed earlier may be stale;
2. the ament index (``ament_index_python``), when importable and the package is
   registered: a colcon install or a sourced ROS workspace;
3. ``<sys.prefix>/share/lwa4_posture_control``: where ``pip install .`` puts data_files.

A place that lacks the requested file is skipped, so a stale share directory that
predates a file does not hide a later place that has it.
"""

from pathlib import Path
import sys

from lwa4_posture_control.errors import ResourceNotFound

PACKAGE_NAME = 'lwa4_posture_control'


def _checkout_root():
    """Repository root if this module runs from a source checkout, else None."""
    root = Path(__file__).resolve().parents[1]
    package_xml = root / 'package.xml'
    if package_xml.is_file() and f'<name>{PACKAGE_NAME}</name>' in package_xml.read_text():
        return root
    return None


def _ament_share():
    """Share directory registered in the ament index, or None without ROS or registration."""
    try:
        from ament_index_python.packages import get_package_share_directory
    except ImportError:
        return None
    try:
        return Path(get_package_share_directory(PACKAGE_NAME))
    except (LookupError, OSError, ValueError):
        # Not registered, or AMENT_PREFIX_PATH unset (OSError).
        return None


def candidate_directories():
    """Share-directory candidates in search order (they need not exist)."""
    candidates = [_checkout_root(), _ament_share(), Path(sys.prefix) / 'share' / PACKAGE_NAME]
    unique = []
    for candidate in candidates:
        if candidate is not None and candidate not in unique:
            unique.append(candidate)
    return unique


def _find(relative):
    """First existing `<candidate>/<relative>`; ResourceNotFound lists every path tried."""
    tried = []
    for directory in candidate_directories():
        path = directory / relative
        if path.exists():
            return path
        tried.append(str(path))
    raise ResourceNotFound(
        f'{PACKAGE_NAME}: cannot find {relative!s}; searched:\n  ' + '\n  '.join(tried)
        + '\nInstall the package (pip install . or colcon build), or run from its checkout.')


def share_directory() -> Path:
    """The package's share directory: the first candidate that holds its package.xml."""
    return _find('package.xml').parent


def urdf_path() -> Path:
    """The LWA4D robot description, ``urdf/lwa4d.urdf``."""
    return _find(Path('urdf') / 'lwa4d.urdf')


def config_path(name: str) -> Path:
    """A file under ``config/``, e.g. ``config_path('controller.yaml')``."""
    return _find(Path('config') / name)


def launch_path(name: str) -> Path:
    """A file under ``launch/``, e.g. ``launch_path('demo.launch.py')``."""
    return _find(Path('launch') / name)
