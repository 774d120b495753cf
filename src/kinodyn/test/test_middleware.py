# SPDX-License-Identifier: Apache-2.0
"""kinodyn's Fast DDS profile: applied only where nothing else configures Fast DDS."""
from pathlib import Path
import xml.etree.ElementTree as ET

from kinodyn.ros import middleware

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


def test_a_users_profiles_file_wins(tmp_path):
    environ = {'FASTRTPS_DEFAULT_PROFILES_FILE': '/etc/robot/fastdds.xml',
               'RMW_IMPLEMENTATION': 'rmw_fastrtps_cpp'}
    before = dict(environ)
    line = middleware.use_kinodyn_profile(environ, str(tmp_path))
    assert environ == before
    assert 'FASTRTPS_DEFAULT_PROFILES_FILE=/etc/robot/fastdds.xml' in line
    assert 'not applied' in line


def test_a_profiles_file_in_the_working_directory_wins(tmp_path):
    (tmp_path / 'DEFAULT_FASTRTPS_PROFILES.xml').write_text('<profiles/>')
    environ = {}
    line = middleware.use_kinodyn_profile(environ, str(tmp_path))
    assert environ == {} and 'DEFAULT_FASTRTPS_PROFILES.xml' in line and 'not applied' in line


def test_a_working_directory_file_fast_dds_skips_does_not_count(tmp_path):
    (tmp_path / 'DEFAULT_FASTRTPS_PROFILES.xml').write_text('<profiles/>')
    environ = {'SKIP_DEFAULT_XML_FILE': '1'}
    middleware.use_kinodyn_profile(environ, str(tmp_path))
    assert environ['FASTRTPS_DEFAULT_PROFILES_FILE'] == middleware.profile_path()


def test_fast_dds_3_names_do_not_count_on_jazzy(tmp_path):
    # Fast DDS 2.14 reads neither: the node would run with no profile at all
    (tmp_path / 'DEFAULT_FASTDDS_PROFILES.xml').write_text('<profiles/>')
    environ = {'FASTDDS_DEFAULT_PROFILES_FILE': '/etc/robot/fastdds.xml'}
    middleware.use_kinodyn_profile(environ, str(tmp_path))
    assert environ['FASTRTPS_DEFAULT_PROFILES_FILE'] == middleware.profile_path()


def test_a_working_directory_it_may_not_search_is_no_configuration(tmp_path, monkeypatch):
    real = Path.is_file

    def refused(path):
        if path.name == 'DEFAULT_FASTRTPS_PROFILES.xml':
            raise PermissionError(13, 'Permission denied', str(path))
        return real(path)
    monkeypatch.setattr(Path, 'is_file', refused)
    environ = {}
    line = middleware.use_kinodyn_profile(environ, str(tmp_path))
    assert environ == {'FASTRTPS_DEFAULT_PROFILES_FILE': middleware.profile_path()}, line


def test_another_middleware_is_left_alone(tmp_path):
    environ = {'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp'}
    line = middleware.use_kinodyn_profile(environ, str(tmp_path))
    assert environ == {'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp'}
    assert 'rmw_cyclonedds_cpp' in line
