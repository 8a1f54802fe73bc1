"""lwa4_posture_control.resources: data files resolve in the source checkout."""

from pathlib import Path

import pytest

from lwa4_posture_control import resources
from lwa4_posture_control.errors import Lwa4Error, ResourceNotFound

REPO = Path(__file__).resolve().parents[1]


def test_urdf_resolves_in_the_source_checkout():
    assert resources.urdf_path() == REPO / 'urdf' / 'lwa4d.urdf'


def test_share_directory_is_the_checkout_root():
    assert resources.share_directory() == REPO


def test_config_path_resolves_in_the_source_checkout(tmp_path):
    # config/ may hold no files yet: plant one for the duration of the test.
    name = f'test_resources_{tmp_path.name}.yaml'
    planted = REPO / 'config' / name
    planted.write_text('sim_arm: {}\n')
    try:
        assert resources.config_path(name) == planted
    finally:
        planted.unlink()


def test_checkout_comes_before_installed_copies():
    candidates = resources.candidate_directories()
    assert candidates[0] == REPO


def test_missing_resource_names_every_place_searched():
    with pytest.raises(ResourceNotFound) as raised:
        resources.launch_path('no_such_file.launch.py')
    message = str(raised.value)
    for directory in resources.candidate_directories():
        assert str(directory / 'launch' / 'no_such_file.launch.py') in message
    assert isinstance(raised.value, Lwa4Error)
    assert isinstance(raised.value, FileNotFoundError)
