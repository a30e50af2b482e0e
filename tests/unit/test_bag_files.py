"""The files of a split bag come in recording order: bag_2 before bag_10 (it sorted as text)."""
from __future__ import annotations

from nlg_sim_pkg.recording.bag_files import mcap_files


def test_split_files_sort_by_their_numbers(tmp_path):
    names = [f'run_{i}.mcap' for i in (10, 2, 0, 1, 11)]
    for name in names:
        (tmp_path / name).write_bytes(b'')
    assert [p.name for p in mcap_files(tmp_path)] == ['run_0.mcap', 'run_1.mcap', 'run_2.mcap', 'run_10.mcap',
                                                      'run_11.mcap']
