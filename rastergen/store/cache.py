"""The prepared-scene cache: content-addressed entries in one folder.

An entry's key is a digest of what the scene is made from (``scene_key``): the
resolved config without its ``render`` and ``dataset`` sections (cameras, image sizes
and surveys do not change a scene) and without the FE panel cache's folder, the ground
motion file's bytes when the motion comes from a file, the building index, whether it
is damaged and in its city, and the model revision (``model_revision``: rastergen's
version and a digest of the code that makes scenes, so an upgrade or a code change
never reads an entry an older model made).

Folder: ``--cache-dir``, else ``$RASTERGEN_CACHE_DIR``, else
``$XDG_CACHE_HOME/rastergen/scenes`` (``~/.cache/rastergen/scenes``). Size cap:
``$RASTERGEN_CACHE_MAX_GB`` (default 20); after each write the least recently used
entries go until the folder fits (opening an entry marks it used).

``SceneCache.get_or_make``: an entry that is truncated, corrupted or of another store
format is reported in one line and made again; two processes making the same entry
take turns on a lock file (the second reads what the first wrote); an entry appears
only by an atomic rename of a complete file (``rastergen.store.container``).
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import logging
import os
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

from rastergen import __version__
from rastergen.errors import EnvironmentProblem
from rastergen.render.bake import BAKE_REVISION
from rastergen.render.upload import UPLOAD_REVISION
from rastergen.spec import RunConfig
from rastergen.store import container
from rastergen.store.prepared import PreparedScene, decode, encode

log = logging.getLogger(__name__)

#: bump when what a prepared scene holds changes meaning (beyond the code digest)
SCENE_REVISION = 1
SUFFIX = ".rgscene"
DEFAULT_MAX_GB = 20.0
_STALE_TMP_S = 3600.0  # a temporary file older than this belongs to a killed writer


def default_cache_dir() -> Path:
    env = os.environ.get("RASTERGEN_CACHE_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "rastergen" / "scenes"


def max_bytes_from_env() -> int:
    text = os.environ.get("RASTERGEN_CACHE_MAX_GB", "")
    try:
        gb = float(text) if text else DEFAULT_MAX_GB
    except ValueError:
        raise EnvironmentProblem(
            f"RASTERGEN_CACHE_MAX_GB={text!r}: expected a number of gigabytes, e.g. 20"
        ) from None
    return int(gb * 2**30)


# the code a prepared scene is made by (the renderer, commands and writers are not)
_MODEL_SOURCES = (
    "core",
    "spec",
    "geometry",
    "structure",
    "damage",
    "materials",
    "scene",
    "constants.py",
    "labels.py",
    "seeding.py",
    "pipeline.py",
    "dataset/instances.py",  # the record's instance table
    "render/pages.py",
    "render/upload.py",
    "render/bake.py",
    "store/prepared.py",
)


@cache
def model_revision() -> str:
    """rastergen's version, the store's revisions and a digest of the source files
    that make scenes (``_MODEL_SOURCES``): a change to that code makes new keys."""
    revisions = f"{__version__}|{SCENE_REVISION}|{UPLOAD_REVISION}|{BAKE_REVISION}"
    h = hashlib.sha256(revisions.encode())
    root = Path(__file__).resolve().parent.parent
    for part in _MODEL_SOURCES:
        paths = sorted((root / part).rglob("*.py")) if (root / part).is_dir() else [root / part]
        for path in paths:
            h.update(path.relative_to(root).as_posix().encode())
            h.update(path.read_bytes())
    return h.hexdigest()[:16]


def scene_key(
    config: RunConfig,
    k: int,
    damaged: bool,
    context: bool,
    base_dir: Path,
    revision: str | None = None,
) -> str:
    """The key of building ``k``'s prepared scene (see the module docstring)."""
    resolved = config.model_dump(mode="json")
    for section in ("render", "dataset", "sweep"):  # how it is seen, not what it is
        resolved.pop(section, None)
    resolved["structure"]["local"].pop("cache_dir", None)  # where panels are kept, not what
    motion = config.structure.ground_motion
    motion_bytes = ""
    if damaged and motion.source == "file" and motion.file:
        path = Path(motion.file)
        path = path if path.is_absolute() else base_dir / path
        with contextlib.suppress(OSError):  # a missing file fails in the analysis, named
            motion_bytes = hashlib.sha256(path.read_bytes()).hexdigest()
    data = {
        "config": resolved,
        "building": k,
        "damaged": damaged,
        "context": context,
        "motion_file": motion_bytes,
        "revision": revision if revision is not None else model_revision(),
    }
    if config.render.ambient_occlusion:  # the bake (rastergen.render.bake) is stored too
        data["ambient_occlusion"] = config.render.ambient_occlusion_directions
    if config.dataset is not None and config.dataset.buildings is not None:
        # the building itself, listed in the dataset section popped above
        data["spec"] = config.dataset.buildings[k].model_dump(mode="json")
    text = json.dumps(data, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:32]


@dataclass(frozen=True)
class EntryInfo:
    key: str
    path: Path
    size: int
    used: float  # last opened (mtime), seconds since the epoch
    label: dict[str, Any]


StageTimer = Callable[[str], AbstractContextManager[None]]


@contextlib.contextmanager
def _untimed(name: str) -> Iterator[None]:
    yield


class SceneCache:
    """Prepared scenes in ``root`` (created if missing; it must be writable)."""

    def __init__(self, root: Path | None = None, max_bytes: int | None = None) -> None:
        self.root = Path(root) if root is not None else default_cache_dir()
        self.max_bytes = max_bytes if max_bytes is not None else max_bytes_from_env()
        self._writers: list[threading.Thread] = []
        try:
            self.root.mkdir(parents=True, exist_ok=True)
            probe = self.root / f".probe.{os.getpid()}"
            probe.write_bytes(b"")
            probe.unlink()
        except OSError as err:
            raise EnvironmentProblem(
                f"scene cache folder {self.root} cannot be written ({err.strerror or err}); "
                "set RASTERGEN_CACHE_DIR or --cache-dir to a writable folder, or run with "
                "--no-cache"
            ) from None

    def path(self, key: str) -> Path:
        return self.root / f"{key}{SUFFIX}"

    def sidecar(self, key: str, name: str) -> Path:
        """A file that belongs to entry ``key`` (e.g. a sweep's surface samples of the
        scene): removed with the entry, not counted in its size."""
        return self.root / f"{key}.{name}"

    # -- reading and making ------------------------------------------------------------
    def load(self, key: str) -> PreparedScene | None:
        """The entry ``key``, or None when there is none or it cannot be read (said in
        one line; the bad file is removed so that it is made again)."""
        path = self.path(key)
        try:
            seen = path.stat()  # the file read: a rebuilt one renamed in since is kept
            meta, arrays = container.read(path)
            scene = decode(meta["scene"], arrays)
        except FileNotFoundError:
            return None
        except (container.CorruptEntry, KeyError, TypeError, ValueError, IndexError) as err:
            what = "written by a newer rastergen" if getattr(err, "newer", False) else "unreadable"
            reason = err.reason if isinstance(err, container.CorruptEntry) else repr(err)
            log.warning("scene cache: entry %s is %s (%s); preparing it again", key, what, reason)
            with contextlib.suppress(OSError):
                now = path.stat()
                if (now.st_ino, now.st_dev) == (seen.st_ino, seen.st_dev):
                    path.unlink()
            return None
        with contextlib.suppress(OSError):
            os.utime(path)  # used now: least-recently-used eviction goes by this
        return scene

    def save(self, key: str, scene: PreparedScene, label: dict[str, Any]) -> int | None:
        """Write entry ``key``; returns its size, or None when the disk refused it (said
        in one line; nothing partial is left)."""
        try:
            meta, arrays = encode(scene)
            size = container.write(
                self.path(key), {"scene": meta, "label": label, "created": time.time()}, arrays
            )
        except (OSError, TypeError, ValueError) as err:  # a full disk, or data JSON refuses
            log.warning(
                "scene cache: could not write entry %s in %s (%s); going on without it",
                key,
                self.root,
                getattr(err, "strerror", None) or err,
            )
            return None
        self.evict(keep=key)
        return size

    def get_or_make(
        self,
        key: str,
        make: Callable[[], PreparedScene],
        label: dict[str, Any],
        stage: StageTimer = _untimed,
        background: bool = True,
    ) -> PreparedScene:
        """Entry ``key`` from the cache, or ``make()`` it and store it. ``stage`` times
        the reading ("open") and writing ("store") apart from ``make``. With
        ``background`` the entry is written on a thread while the caller goes on to
        render (``wait`` joins it; the interpreter also waits for it at exit); the
        entry's lock is held until it is written."""
        with stage("open"):
            got = self.load(key)
        if got is not None:
            return got
        fh = self._acquire(key)
        try:
            with stage("open"):  # another process may have made it while we waited
                got = self.load(key)
            if got is not None:
                self._release(fh)
                return got
            made = make()
        except BaseException:
            self._release(fh)
            raise

        def store() -> None:
            try:
                with stage("store"):
                    self.save(key, made, label)
            finally:
                self._release(fh)

        if background:
            writer = threading.Thread(target=store, name=f"scene-cache-{key[:8]}")
            self._writers.append(writer)
            writer.start()
        else:
            store()
        return made

    def wait(self) -> None:
        """Wait until every entry this cache is writing is on disk."""
        while self._writers:
            self._writers.pop().join()

    def _acquire(self, key: str) -> Any:
        fh = open(self.root / f"{key}.lock", "a+b")  # noqa: SIM115 - released by _release
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
        return fh

    @staticmethod
    def _release(fh: Any) -> None:
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)
        finally:
            fh.close()

    # -- listing and pruning -------------------------------------------------------------
    def entries(self, labels: bool = True) -> list[EntryInfo]:
        """Every complete entry, least recently used first; ``labels`` False leaves the
        headers unread (size and last use only, as eviction needs)."""
        out = []
        for path in self.root.glob(f"*{SUFFIX}"):
            try:
                st = path.stat()
                label = container.read_header(path)["meta"].get("label", {}) if labels else {}
            except (OSError, container.CorruptEntry):
                label = {"unreadable": True}
                try:
                    st = path.stat()
                except OSError:
                    continue
            out.append(EntryInfo(path.name[: -len(SUFFIX)], path, st.st_size, st.st_mtime, label))
        return sorted(out, key=lambda e: (e.used, e.key))

    def total_bytes(self) -> int:
        return sum(e.size for e in self.entries(labels=False))

    def remove(self, key: str) -> bool:
        """Remove entry ``key`` unless a process holds its lock; True when removed."""
        lock = self.root / f"{key}.lock"
        with open(lock, "a+b") as fh:
            try:
                fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                return False  # being made or read by another process
            try:
                self.path(key).unlink(missing_ok=True)
                for side in self.root.glob(f"{key}.*"):  # its sidecars (and the lock)
                    if side != lock:
                        side.unlink(missing_ok=True)
                lock.unlink(missing_ok=True)
            finally:
                fcntl.flock(fh.fileno(), fcntl.LOCK_UN)
        return True

    def evict(self, max_bytes: int | None = None, keep: str | None = None) -> list[EntryInfo]:
        """Remove least recently used entries until the folder holds at most
        ``max_bytes`` (the cap by default), never ``keep``; also temporary files of
        killed writers. Returns the removed entries."""
        cap = self.max_bytes if max_bytes is None else max_bytes
        now = time.time()
        for tmp in self.root.glob(f".*{SUFFIX}.*.tmp"):
            with contextlib.suppress(OSError):
                if now - tmp.stat().st_mtime > _STALE_TMP_S:
                    tmp.unlink()
        entries = self.entries(labels=False)
        total = sum(e.size for e in entries)
        removed = []
        for e in entries:
            if total <= cap:
                break
            if e.key == keep:
                continue
            if self.remove(e.key):
                total -= e.size
                removed.append(e)
        return removed

    def prune(self, older_than_s: float | None = None, everything: bool = False) -> list[EntryInfo]:
        """Remove every entry (``everything``), those unused for ``older_than_s``, or
        (neither) the least recently used beyond the size cap."""
        if not everything and older_than_s is None:
            return self.evict()
        now = time.time()
        removed = []
        for e in self.entries():
            if (everything or now - e.used > (older_than_s or 0)) and self.remove(e.key):
                removed.append(e)
        return removed
