"""Dump reader on a recorded LIGGGHTS dump (fixtures/README.md says how it was made)."""

from __future__ import annotations

import gzip
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

from orchestrator.io.dump import iter_dump, snapshot_to_vtk

FIXTURE = Path(__file__).parent / "fixtures" / "dump.fixture"


def test_reads_every_snapshot_of_the_fixture():
    snaps = list(iter_dump(FIXTURE))
    assert [s.timestep for s in snaps] == [0, 500, 1000]
    assert [s.natoms for s in snaps] == [0, 20, 20]  # grains are inserted at step 1
    last = snaps[-1]
    assert last.columns == ("id", "type", "x", "y", "z", "vx", "vy", "vz", "radius")
    np.testing.assert_allclose(last.box, [[0, 0.004]] * 3)
    assert np.all(last.column("radius") == 0.00025)
    assert sorted(last.frame()["id"]) == list(range(1, 21))
    # grains fall under gravity from rest: all move down after 2 ms
    assert np.all(last.column("vz") < 0)


def test_matches_a_plain_text_parse():
    lines = FIXTURE.read_text().splitlines()
    start = [i for i, line in enumerate(lines) if line.startswith("ITEM: ATOMS")][-1]
    expected = np.array([[float(v) for v in line.split()] for line in lines[start + 1:start + 21]])
    np.testing.assert_array_equal(list(iter_dump(FIXTURE))[-1].data, expected)


def test_gzip_gives_the_same_snapshots(tmp_path):
    gz = tmp_path / "dump.fixture.gz"
    gz.write_bytes(gzip.compress(FIXTURE.read_bytes()))
    for a, b in zip(iter_dump(FIXTURE), iter_dump(gz), strict=True):
        assert a.timestep == b.timestep
        np.testing.assert_array_equal(a.data, b.data)


def test_unknown_item_blocks_are_skipped(tmp_path):
    text = FIXTURE.read_text().replace("ITEM: TIMESTEP", "ITEM: LABEL\nsilo run\nITEM: TIMESTEP")
    labelled = tmp_path / "labelled.dump"
    labelled.write_text(text)
    assert [s.timestep for s in iter_dump(labelled)] == [0, 500, 1000]


def test_truncated_last_snapshot_is_dropped(tmp_path):
    cut = tmp_path / "cut.dump"
    cut.write_text(FIXTURE.read_text()[:-200])
    assert [s.timestep for s in iter_dump(cut)] == [0, 500]


def test_column_selection():
    snap = list(iter_dump(FIXTURE, columns=["z", "id"]))[-1]
    assert snap.columns == ("z", "id") and snap.data.shape == (20, 2)
    with pytest.raises(KeyError, match="omegax"):
        list(iter_dump(FIXTURE, columns=["omegax"]))


def test_vtk_conversion(tmp_path):
    import pyvista

    path = snapshot_to_vtk(list(iter_dump(FIXTURE))[-1], tmp_path / "grains.vtp")
    cloud = pyvista.read(path)
    assert cloud.n_points == 20
    assert {"radius", "velocity", "id"} <= set(cloud.point_data.keys())


def _repeat(tmp_path: Path, copies: int) -> Path:
    big = tmp_path / f"big{copies}.dump"
    block = FIXTURE.read_text().split("ITEM: TIMESTEP")[-1]
    big.write_text(("ITEM: TIMESTEP" + block) * copies)
    return big


def _peak(path: Path) -> int:
    tracemalloc.start()
    for _ in iter_dump(path):
        pass
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak


def test_memory_does_not_grow_with_the_number_of_snapshots(tmp_path):
    from orchestrator.io.dump import CHUNK_BYTES

    few, many = _repeat(tmp_path, 200), _repeat(tmp_path, 2000)
    assert CHUNK_BYTES < few.stat().st_size < many.stat().st_size / 5  # both longer than a chunk
    small, large = _peak(few), _peak(many)
    assert large < 1.5 * small + 64_000


def test_follows_a_dump_while_it_is_written(tmp_path):
    """A writer appends the fixture in ragged pieces (cut mid-line and mid-header); the follower
    yields exactly the snapshots of the finished file, each as soon as it is complete."""
    import threading
    import time

    data = FIXTURE.read_bytes()
    growing = tmp_path / "growing.dump"
    done = threading.Event()
    cuts = [0, 37, 400, 1111, len(data) // 2, len(data) - 5, len(data)]

    def write() -> None:
        time.sleep(0.1)  # the follower starts before the file exists
        with open(growing, "wb") as out:
            for a, b in zip(cuts, cuts[1:]):
                out.write(data[a:b])
                out.flush()
                time.sleep(0.08)
        done.set()

    writer = threading.Thread(target=write)
    writer.start()
    followed = list(iter_dump(growing, writer_done=done))
    writer.join()
    expected = list(iter_dump(FIXTURE))
    assert [s.timestep for s in followed] == [s.timestep for s in expected]
    for a, b in zip(followed, expected):
        np.testing.assert_array_equal(a.data, b.data)


def test_following_a_dump_never_written_ends_when_the_writer_does(tmp_path):
    import threading

    done = threading.Event()
    done.set()
    assert list(iter_dump(tmp_path / "never.dump", writer_done=done)) == []


def test_a_corrupt_atom_line_is_an_error_not_a_silent_drop(tmp_path):
    text = FIXTURE.read_text().splitlines(keepends=True)
    last_atoms = max(i for i, line in enumerate(text) if line.startswith("ITEM: ATOMS"))
    text[last_atoms + 3] = "1 1 0.001\n"  # a line with too few values
    bad = tmp_path / "bad.dump"
    bad.write_text("".join(text))
    with pytest.raises(ValueError, match="timestep 1000"):
        list(iter_dump(bad))
