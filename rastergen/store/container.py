"""One store entry on disk: a JSON header and zstandard-compressed arrays, in one file.

Layout (little-endian)::

    b"RGSTORE\\0"  u32 format  u32 0  u64 header length
    header: JSON {"meta": ..., "arrays": [{dtype, shape, offset, size}], "total": bytes}
    the arrays, each one zstandard frame (content size and XXH64 checksum on)
    b"RGSTEND\\0"  16-byte BLAKE2b digest of the header

A reader checks the magic, the format, the total length (a truncated file), the
header's digest and each frame's checksum (a corrupted one), and says which check
failed. ``write`` writes a temporary file beside the entry, flushes it to disk and
renames it into place, so a reader sees a whole entry or none: a kill or a full disk
mid-write leaves only a temporary file, which no reader opens.

The file is memory-mapped for reading: frames decompress straight from the page
cache, on two threads (zstandard releases the GIL).
"""

from __future__ import annotations

import hashlib
import json
import mmap
import os
import struct
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import zstandard

#: the container layout; a file of another format is not read (it is rebuilt)
FORMAT = 1
MAGIC = b"RGSTORE\0"
END = b"RGSTEND\0"
_HEAD = struct.Struct("<8sIIQ")
_DIGEST = 16
LEVEL = 3  # zstandard level: about 9x on the damaged quickstart's maps, ~0.5 GB/s a core


class CorruptEntry(Exception):
    """An entry that is not read: ``reason`` says which check failed."""

    def __init__(self, reason: str, newer: bool = False) -> None:
        super().__init__(reason)
        self.reason, self.newer = reason, newer


def _digest(data: bytes) -> bytes:
    return hashlib.blake2b(data, digest_size=_DIGEST).digest()


def write(
    path: Path,
    meta: dict[str, Any],
    arrays: list[np.ndarray],
    threads: int = 2,
    before_rename: Callable[[Path], None] | None = None,
) -> int:
    """Write an entry atomically; returns its size in bytes. ``before_rename`` (tests)
    is called with the complete temporary file before it is renamed into place."""
    local = threading.local()  # a compressor per thread: one must not be shared

    def compress(a: np.ndarray) -> bytes:
        if not hasattr(local, "c"):
            local.c = zstandard.ZstdCompressor(level=LEVEL, write_checksum=True)
        return bytes(local.c.compress(np.ascontiguousarray(a).data))

    frames = parallel_map(compress, arrays, threads)
    table, offset = [], 0
    for a, f in zip(arrays, frames, strict=True):
        table.append(
            {"dtype": a.dtype.str, "shape": list(a.shape), "offset": offset, "size": len(f)}
        )
        offset += len(f)
    body = offset

    def header(total: int) -> bytes:
        return json.dumps(
            {"meta": meta, "arrays": table, "total": total}, separators=(",", ":")
        ).encode()

    # the total length is in the header, whose length depends on it: settle it
    total = 0
    for _ in range(3):
        head = header(total)
        total = _HEAD.size + len(head) + body + len(END) + _DIGEST
    head = header(total)
    assert _HEAD.size + len(head) + body + len(END) + _DIGEST == total
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as fh:
            fh.write(_HEAD.pack(MAGIC, FORMAT, 0, len(head)))
            fh.write(head)
            for f in frames:
                fh.write(f)
            fh.write(END + _digest(head))
            fh.flush()
            os.fsync(fh.fileno())
        if before_rename is not None:
            before_rename(tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    _fsync_dir(path.parent)
    return total


T = TypeVar("T")
R = TypeVar("R")


def parallel_map(fn: Callable[[T], R], items: list[T], threads: int) -> list[R]:
    """``[fn(x) for x in items]`` on ``threads`` plain threads, in order; the first
    exception is raised. Plain threads, not an executor: an entry may be written on a
    background thread that runs on while the interpreter shuts down, when
    ``concurrent.futures`` takes no new work."""
    out: list[Any] = [None] * len(items)
    errors: list[BaseException] = []
    lock = threading.Lock()
    todo = iter(range(len(items)))

    def work() -> None:
        while not errors:
            with lock:
                i = next(todo, None)
            if i is None:
                return
            try:
                out[i] = fn(items[i])
            except BaseException as err:
                errors.append(err)

    workers = [threading.Thread(target=work) for _ in range(max(1, min(threads, len(items))))]
    for w in workers:
        w.start()
    for w in workers:
        w.join()
    if errors:
        raise errors[0]
    return out


def _fsync_dir(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def read_header(path: Path) -> dict[str, Any]:
    """The header of an entry (meta, array table), checked; raises ``CorruptEntry``."""
    with open(path, "rb") as fh:
        return _header(fh.read(_HEAD.size), fh, os.fstat(fh.fileno()).st_size)


def _header(first: bytes, fh: Any, size: int) -> dict[str, Any]:
    if len(first) < _HEAD.size:
        raise CorruptEntry(f"truncated: {size} bytes, shorter than the header")
    magic, fmt, _, n = _HEAD.unpack(first)
    if magic != MAGIC:
        raise CorruptEntry("not a rastergen store entry (bad magic)")
    if fmt != FORMAT:
        newer = fmt > FORMAT
        raise CorruptEntry(
            f"written in store format {fmt}, this rastergen reads format {FORMAT}", newer=newer
        )
    head = fh.read(n)
    if len(head) < n:
        raise CorruptEntry(f"truncated: {size} bytes, shorter than its header")
    try:
        header: dict[str, Any] = json.loads(head)
    except ValueError:
        raise CorruptEntry("header is not valid JSON") from None
    if header.get("total") != size:
        raise CorruptEntry(
            f"truncated or padded: {size} bytes, the header says {header.get('total')}"
        )
    fh.seek(size - len(END) - _DIGEST)
    tail = fh.read(len(END) + _DIGEST)
    if tail[: len(END)] != END or tail[len(END) :] != _digest(head):
        raise CorruptEntry("header checksum mismatch")
    header["_start"] = _HEAD.size + n
    return header


def read(path: Path, threads: int = 2) -> tuple[dict[str, Any], list[np.ndarray]]:
    """The meta and arrays of an entry, every check made; raises ``CorruptEntry`` (and
    ``FileNotFoundError`` when there is none)."""
    with open(path, "rb") as fh:
        size = os.fstat(fh.fileno()).st_size
        header = _header(fh.read(_HEAD.size), fh, size)
        with mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as mm:
            view = memoryview(mm)
            start = header["_start"]
            local = threading.local()

            def decompress(job: tuple[int, dict[str, Any]]) -> np.ndarray:
                i, spec = job
                if not hasattr(local, "d"):
                    local.d = zstandard.ZstdDecompressor()
                a, b = start + spec["offset"], start + spec["offset"] + spec["size"]
                dtype, shape = np.dtype(spec["dtype"]), tuple(spec["shape"])
                n = int(np.prod(shape)) * dtype.itemsize
                if b > size - len(END) - _DIGEST:
                    raise CorruptEntry(f"array {i} runs past the end of the file")
                try:
                    raw = local.d.decompress(view[a:b], max_output_size=n)
                except zstandard.ZstdError as err:
                    raise CorruptEntry(f"array {i}: {err}") from None
                if len(raw) != n:
                    raise CorruptEntry(f"array {i}: {len(raw)} bytes, expected {n}")
                return np.frombuffer(raw, dtype).reshape(shape)  # read-only, no copy

            try:
                arrays = parallel_map(decompress, list(enumerate(header["arrays"])), threads)
            finally:
                view.release()
    return header["meta"], arrays
