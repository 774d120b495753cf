# SPDX-License-Identifier: Apache-2.0
"""kinodyn's Fast DDS profile: applied only where nothing else configures Fast DDS."""
from pathlib import Path
import xml.etree.ElementTree as ET

from kinodyn.ros import middleware
import pytest

NS = {'f': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}


def test_the_installed_profile_shortens_the_default_writers_heartbeat():
    root = ET.parse(middleware.profile_path()).getroot()
    writers = root.findall('f:data_writer', NS)
    assert [w.get('is_default_profile') for w in writers] == ['true']
    period = writers[0].find('f:times/f:heartbeatPeriod', NS)
    seconds = int(period.find('f:sec', NS).text) + int(period.find('f:nanosec', NS).text) * 1e-9
    assert 0.0 < seconds < 3.0           # Fast DDS's default is 3 s (the module docstring)


def test_nothing_configured_the_profile_is_named(tmp_path):
    environ = {}
    line = middleware.use_kinodyn_profile(environ, str(tmp_path))
    assert environ == {'FASTRTPS_DEFAULT_PROFILES_FILE': middleware.profile_path()}
    assert Path(environ['FASTRTPS_DEFAULT_PROFILES_FILE']).is_file()
    assert middleware.profile_path() in line


@pytest.mark.parametrize('name', middleware.PROFILE_VARIABLES)
def test_a_users_profiles_file_wins(tmp_path, name):
    environ = {name: '/etc/robot/fastdds.xml', 'RMW_IMPLEMENTATION': 'rmw_fastrtps_cpp'}
    line = middleware.use_kinodyn_profile(environ, str(tmp_path))
    assert environ == {name: '/etc/robot/fastdds.xml', 'RMW_IMPLEMENTATION': 'rmw_fastrtps_cpp'}
    assert f'{name}=/etc/robot/fastdds.xml' in line and 'not applied' in line


@pytest.mark.parametrize('name', middleware.WORKING_DIRECTORY_FILES)
def test_a_profiles_file_in_the_working_directory_wins(tmp_path, name):
    (tmp_path / name).write_text('<profiles/>')
    environ = {}
    line = middleware.use_kinodyn_profile(environ, str(tmp_path))
    assert environ == {} and name in line and 'not applied' in line


def test_another_middleware_is_left_alone(tmp_path):
    environ = {'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp'}
    line = middleware.use_kinodyn_profile(environ, str(tmp_path))
    assert environ == {'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp'}
    assert 'rmw_cyclonedds_cpp' in line
