"""dem.atomic.atomic_write: readers and concurrent writers never meet half a file."""

import multiprocessing

import numpy as np
import pytest

from dem.atomic import atomic_write


def test_write_replaces_the_file_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "sub" / "bed.npz"
    atomic_write(target, lambda handle: np.savez(handle, x=np.arange(3)))
    atomic_write(target, lambda handle: np.savez(handle, x=np.arange(5)))
    assert np.array_equal(np.load(target)["x"], np.arange(5))
    assert [p.name for p in target.parent.iterdir()] == ["bed.npz"]


def test_a_failed_write_keeps_the_old_content_and_removes_its_temporary(tmp_path):
    target = tmp_path / "results.json"
    atomic_write(target, lambda handle: handle.write(b"old"))

    def half_then_fail(handle):
        handle.write(b"ne")
        raise KeyboardInterrupt  # an interrupted run, the case the helper exists for

    with pytest.raises(KeyboardInterrupt):
        atomic_write(target, half_then_fail)
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["results.json"]


def _write_many(path, payload, times, start):
    start.wait()  # both processes write at the same moment
    for _ in range(times):
        atomic_write(path, lambda handle: handle.write(payload))


def test_two_processes_writing_the_same_path_leave_one_whole_file(tmp_path):
    # the race that a fixed temporary name loses (FileNotFoundError or a torn file)
    target = tmp_path / "shared.bin"
    payloads = [bytes([k]) * 200_000 for k in (1, 2)]
    context = multiprocessing.get_context("spawn")
    start = context.Barrier(2)
    workers = [context.Process(target=_write_many, args=(target, p, 200, start))
               for p in payloads]
    for worker in workers:
        worker.start()
    for worker in workers:
        worker.join(timeout=120)
    assert [worker.exitcode for worker in workers] == [0, 0]
    assert target.read_bytes() in payloads
    assert [p.name for p in tmp_path.iterdir()] == ["shared.bin"]
