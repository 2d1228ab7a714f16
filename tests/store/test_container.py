"""The store's entry file: what is written is read back; a damaged file is refused,
saying why; a writer killed before the rename leaves nothing that reads as an entry."""

from __future__ import annotations

import multiprocessing
import os
import struct
from pathlib import Path

import numpy as np
import pytest

from rastergen.store import container
from rastergen.store.container import CorruptEntry


def _arrays() -> list[np.ndarray]:
    rng = np.random.default_rng(3)
    return [
        rng.integers(0, 256, (64, 48, 4), dtype=np.uint8),
        rng.standard_normal((100, 18)).astype(np.float32),
        np.arange(30, dtype=np.uint32),
        np.zeros((0, 3), np.float32),
        np.full((8, 8), 7, np.uint16),
    ]


@pytest.fixture
def entry(tmp_path) -> Path:
    path = tmp_path / "e.rgscene"
    size = container.write(path, {"what": "test", "n": [1, 2]}, _arrays())
    assert path.stat().st_size == size
    return path


def test_an_entry_reads_back_exactly(entry):
    meta, arrays = container.read(entry)
    assert meta == {"what": "test", "n": [1, 2]}
    for got, want in zip(arrays, _arrays(), strict=True):
        assert got.dtype == want.dtype and got.shape == want.shape
        assert np.array_equal(got, want)
    assert container.read_header(entry)["meta"] == meta


def test_a_truncated_entry_is_refused(entry):
    data = entry.read_bytes()
    for cut in (len(data) - 1, len(data) // 2, 30, 0):
        entry.write_bytes(data[:cut])
        with pytest.raises(CorruptEntry, match="truncated"):
            container.read(entry)


def test_a_flipped_byte_anywhere_is_refused(entry):
    data = entry.read_bytes()
    n = struct.unpack("<8sIIQ", data[:24])[3]
    body = 24 + n
    # in the header, in the first array's frame, in the last frame, in the trailer
    for at in (30, body + 40, len(data) - 40, len(data) - 3):
        bad = bytearray(data)
        bad[at] ^= 0x10
        entry.write_bytes(bytes(bad))
        with pytest.raises(CorruptEntry):
            container.read(entry)


def test_another_format_is_refused_and_a_newer_one_says_so(entry):
    data = bytearray(entry.read_bytes())
    data[8:12] = struct.pack("<I", container.FORMAT + 1)
    entry.write_bytes(bytes(data))
    with pytest.raises(CorruptEntry, match="format") as err:
        container.read(entry)
    assert err.value.newer
    data[0:8] = b"NOTMINE\0"
    entry.write_bytes(bytes(data))
    with pytest.raises(CorruptEntry, match="magic"):
        container.read(entry)


def _killed_writer(path: str) -> None:
    def die(tmp: Path) -> None:
        assert tmp.is_file() and tmp.stat().st_size > 0  # complete, not yet renamed
        os._exit(9)  # as a kill would: no cleanup, no exception handlers

    container.write(Path(path), {"x": 1}, _arrays(), before_rename=die)


def test_a_writer_killed_before_the_rename_leaves_no_entry(tmp_path):
    path = tmp_path / "k.rgscene"
    proc = multiprocessing.get_context("spawn").Process(target=_killed_writer, args=(str(path),))
    proc.start()
    proc.join(60)
    assert proc.exitcode == 9
    assert not path.exists()  # only a temporary file, which no reader opens
    assert [p.name for p in tmp_path.iterdir()] == [f".k.rgscene.{proc.pid}.tmp"]


def test_a_failed_write_removes_its_temporary_file(tmp_path):
    def full(tmp: Path) -> None:
        raise OSError(28, "No space left on device")

    with pytest.raises(OSError, match="No space"):
        container.write(tmp_path / "f.rgscene", {}, _arrays(), before_rename=full)
    assert list(tmp_path.iterdir()) == []


def test_parallel_map_keeps_order_and_raises_the_first_error():
    assert container.parallel_map(lambda x: x * x, list(range(50)), 3) == [x * x for x in range(50)]

    def boom(x: int) -> int:
        if x == 7:
            raise ValueError("seven")
        return x

    with pytest.raises(ValueError, match="seven"):
        container.parallel_map(boom, list(range(20)), 2)
