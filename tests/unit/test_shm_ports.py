"""nodes/shm_ports.py: the lock files of crashed processes' Fast DDS ports that a live process still
maps are held; nothing else is touched."""
import fcntl
import io
import os
import subprocess
import sys

from nlg_sim_pkg.nodes import shm_ports

NAMES = ('fastrtps_port7004_el', 'fastrtps_port7004', 'fastrtps_port7002_el', 'fastrtps_port7002',
         'fastrtps_port7006_el', 'fastrtps_port7006', 'fastrtps_port7008_el', 'fastrtps_port7004_mutex',
         'fastrtps_port7400_sl', 'fastrtps_0123456789abcdef_el', 'fastrtps_portx_el')


def locked_elsewhere(path):
    """A process that holds path's flock (a live Fast DDS port owner) until it is killed."""
    code = ('import fcntl, os, sys, time; fd = os.open(sys.argv[1], os.O_RDONLY); '
            'fcntl.flock(fd, fcntl.LOCK_EX); print("locked", flush=True); time.sleep(600)')
    proc = subprocess.Popen([sys.executable, '-c', code, str(path)], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == 'locked'
    return proc


def can_lock(path):
    """What Fast DDS does to a port's lock file (RobustExclusiveLock: its own open, flock LOCK_NB)."""
    fd = os.open(path, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return True
    except BlockingIOError:
        return False
    finally:
        os.close(fd)


def fake_proc(tmp_path, mapped):
    """A /proc with one process that maps the given segment files (and a library, and a process
    whose maps cannot be read)."""
    proc = tmp_path / 'proc'
    (proc / '4242').mkdir(parents=True)
    lines = ['7f0000000000-7f0000001000 r-xp 00000000 08:01 1234 /usr/lib/libc.so.6']
    lines += [f'7f00000{i}0000-7f00000{i}1000 rw-s 00000000 00:1a {p.stat().st_ino} {p}' for i, p in enumerate(mapped)]
    (proc / '4242' / 'maps').write_text('\n'.join(lines) + '\n')
    (proc / '4343').mkdir()  # no maps file: gone meanwhile
    (proc / 'self').mkdir()
    return proc


def test_unlocked_port_locks_whose_segment_a_live_process_maps_are_held_and_nothing_else(tmp_path):
    shm = tmp_path / 'shm'
    shm.mkdir()
    for name in NAMES:
        (shm / name).write_bytes(b'')
    crashed, live = shm / 'fastrtps_port7004_el', shm / 'fastrtps_port7002_el'
    proc = fake_proc(tmp_path, [shm / 'fastrtps_port7004', shm / 'fastrtps_port7002'])  # 7006: nobody maps it
    owner = locked_elsewhere(live)
    try:
        assert can_lock(crashed)  # before: a new participant would take the crashed one's port over
        assert shm_ports.hold_crashed_ports(shm, proc) == [7004]
        assert not can_lock(crashed)  # in this process too (flock is per open file)
        assert can_lock(shm / 'fastrtps_port7006_el')  # a zombie nobody maps: Fast DDS may reuse it
        assert can_lock(shm / 'fastrtps_port7008_el')  # no segment at all
        assert crashed in shm_ports.held_lock_files() and live not in shm_ports.held_lock_files()
        assert shm_ports.hold_crashed_ports(shm, proc) == []  # held once
        assert owner.poll() is None and not can_lock(live)  # the live owner's lock is left as it was
        assert sorted(p.name for p in shm.iterdir()) == sorted(NAMES)  # nothing removed or made
    finally:
        owner.kill()
        owner.wait()
    # the owner crashed while a peer maps its port: a zombie to hold now
    assert shm_ports.hold_crashed_ports(shm, proc) == [7002]
    assert not can_lock(live)


def test_the_node_says_which_ports_it_holds_and_that_fast_dds_will_complain_about_them():
    out = io.StringIO()
    shm_ports.say_held([7003, 27911], out)
    line = out.getvalue()
    assert line.startswith('holding 2 shared-memory port(s)') and 'fastrtps_port7003, fastrtps_port27911' in line
    assert 'open_and_lock_file failed' in line
    out = io.StringIO()
    shm_ports.say_held([], out)
    assert out.getvalue() == ''


def test_missing_directories_hold_nothing(tmp_path):
    assert shm_ports.hold_crashed_ports(tmp_path / 'missing', tmp_path / 'proc') == []
    assert shm_ports.port_lock_files(tmp_path / 'missing') == {}
    assert shm_ports.mapped_port_segments(tmp_path / 'missing') == set()


def test_the_lock_files_are_found_by_their_fast_dds_names(tmp_path):
    for name in NAMES:
        (tmp_path / name).write_bytes(b'')
    assert shm_ports.port_lock_files(tmp_path) == {port: tmp_path / f'fastrtps_port{port}_el'
                                                   for port in (7002, 7004, 7006, 7008)}
