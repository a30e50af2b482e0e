"""The Fast DDS writer profile our nodes start with (nodes/writer_profile.py): written once and named
in FASTRTPS_DEFAULT_PROFILES_FILE unless the user configures Fast DDS; what it sets is one default
data_writer's NACK suppression, nothing else. Its effect on the loop is bench_nodes.py's to measure
(context switches per step with and without it)."""
import xml.etree.ElementTree as ET

import pytest

from nlg_sim_pkg.nodes.writer_profile import (
    CWD_PROFILES,
    PROFILE_XML,
    PROFILES_VARIABLE,
    SUPPRESSION_S,
    USER_SETTINGS,
    use_writer_profile,
)

NS = '{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}'


def test_the_profile_is_one_default_data_writer_with_the_nack_suppression_only():
    profiles = ET.fromstring(PROFILE_XML).find(f'{NS}profiles')
    (writer,) = list(profiles)
    assert writer.tag == f'{NS}data_writer' and writer.get('is_default_profile') == 'true'
    (times,) = list(writer)
    (suppression,) = list(times)
    assert suppression.tag == f'{NS}nackSupressionDuration'  # Fast DDS's spelling
    assert int(suppression.find(f'{NS}sec').text) == 0
    assert int(suppression.find(f'{NS}nanosec').text) == round(SUPPRESSION_S * 1e9)
    assert 0.001 < SUPPRESSION_S <= 0.01, 'longer than a step, short against a repair'


def test_it_is_written_once_and_named_for_the_process(tmp_path):
    env = {}
    path = use_writer_profile(env, cwd=tmp_path, directory=tmp_path / 'profiles')
    assert env == {PROFILES_VARIABLE: str(path)} and path.read_text() == PROFILE_XML
    stamp = path.stat().st_mtime_ns
    assert use_writer_profile({}, cwd=tmp_path, directory=tmp_path / 'profiles') == path
    assert path.stat().st_mtime_ns == stamp and len(list(path.parent.iterdir())) == 1, 'not rewritten'
    path.write_text('changed')
    use_writer_profile({}, cwd=tmp_path, directory=tmp_path / 'profiles')
    assert path.read_text() == PROFILE_XML, 'a file that differs is replaced'


@pytest.mark.parametrize('name', USER_SETTINGS)
def test_a_user_who_configures_fast_dds_keeps_that_configuration(tmp_path, name):
    env = {name: '/somewhere/theirs.xml' if 'FILE' in name else '1'}
    assert use_writer_profile(env, cwd=tmp_path, directory=tmp_path / 'profiles') is None
    assert env == {name: env[name]} and not (tmp_path / 'profiles').exists()


def test_a_profiles_file_in_the_working_directory_is_the_users_too(tmp_path):
    (tmp_path / CWD_PROFILES).write_text('<dds/>')
    env = {}
    assert use_writer_profile(env, cwd=tmp_path, directory=tmp_path / 'profiles') is None and env == {}


def test_a_directory_that_cannot_be_written_leaves_fast_dds_defaults(tmp_path):
    blocker = tmp_path / 'file'
    blocker.write_text('')
    env = {}
    assert use_writer_profile(env, cwd=tmp_path, directory=blocker / 'profiles') is None and env == {}
