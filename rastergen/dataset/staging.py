"""An output folder that a command replaces as one step, or refuses to touch.

A command (``building``, ``render``, ``analyze``, ``damage``) writes its files into a
hidden staging folder beside ``--out``; ``Staging.commit`` then makes that folder
``--out`` in one rename. Where ``--out`` already exists, the two folders are swapped
atomically (Linux ``renameat2(RENAME_EXCHANGE)``) and the old output is deleted
after the swap, so at every instant ``--out`` holds either the whole old output or the
whole new one, never a mix. A failed run deletes only its staging folder.

Every output folder carries a marker, ``.rastergen-output.json``: the command that
wrote it, the rastergen version and every entry it wrote. A command replaces only a
missing or empty folder or its own earlier output with nothing added; any other
folder (another command's output, a dataset, a user's files) is refused with
``ConfigError`` (exit 2) before any work is done, and left as it was.

Hidden folders beside ``--out`` (names for ``--out`` = ``R``):

=================  ===============================================================
``.R.partial``     the new output being written; after a swap, the old output
                   being deleted
``.R.old``         the old output set aside where the atomic swap is unavailable
                   (rename aside, then rename in)
=================  ===============================================================

A run killed at any point leaves ``R`` whole (old or new) or, in the set-aside
fallback only, missing with its old output whole in ``.R.old``; the next run into
``R`` moves that back and deletes the other leftovers. Two runs into the same
``--out`` at the same time are not supported.
"""

from __future__ import annotations

import ctypes
import errno
import functools
import json
import os
import shutil
from collections.abc import Callable
from pathlib import Path
from types import TracebackType

from rastergen import __version__
from rastergen.errors import ConfigError

MARKER = ".rastergen-output.json"
"""Name of the marker file inside every command's output folder."""

_MARKER_FORMAT = 1
_AT_FDCWD = -100
_RENAME_EXCHANGE = 2
# errors that mean "this kernel, libc or file system cannot exchange": fall back
_NO_EXCHANGE = {errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP, errno.ENOTSUP}


class Staging:
    """The output folder ``out`` of one run of ``command``.

    Constructing it checks ``out`` (refusing a folder that ``command`` may not
    replace); ``with`` opens an empty staging folder; files go into ``dir`` (or
    ``path(name)``); ``commit`` checks ``out`` again and swaps the staging folder in.
    Leaving the ``with`` block without a commit, by an error or an interrupt,
    deletes the staging folder and leaves ``out`` as it was.
    """

    def __init__(self, out: Path, command: str) -> None:
        self.out = out
        self.command = command
        # a symlinked --out stays a link: the folder it points to is replaced
        self._target = out.resolve() if out.is_symlink() else out
        self.dir = self._target.parent / f".{self._target.name}.partial"
        self._old = self._target.parent / f".{self._target.name}.old"
        _recover(self._target, self._old)
        self.check()

    def check(self) -> None:
        """Raise ``ConfigError`` unless ``out`` is missing, empty or this command's
        earlier output (nothing in it that the marker does not list)."""
        problem = _refusal(self._target, self.command)
        if problem:
            raise ConfigError(
                [
                    f"--out: {self.out} {problem}; 'rastergen {self.command}' writes only "
                    "into a missing or empty folder or over its own earlier output: "
                    "choose another --out, or move away what is there"
                ]
            )

    def __enter__(self) -> Staging:
        self.check()
        self._target.parent.mkdir(parents=True, exist_ok=True)
        _remove(self.dir)
        _remove(self._old)
        self.dir.mkdir()
        return self

    def path(self, name: str) -> Path:
        """Where the file ``name`` (relative to ``out``) is written until the commit."""
        return self.dir / name

    def commit(self) -> list[Path]:
        """Make the staging folder ``out`` in one step and delete the old output.

        Returns the top-level entries of the new ``out`` (the marker left out),
        sorted. Raises ``ConfigError`` (and changes nothing) where something other
        than this command's output appeared in ``out`` during the run.
        """
        self.check()
        entries = _entries(self.dir)
        marker = {
            "format": _MARKER_FORMAT,
            "command": self.command,
            "rastergen": __version__,
            "entries": entries,
        }
        (self.dir / MARKER).write_text(json.dumps(marker, indent=2) + "\n", encoding="utf-8")
        _sync_tree(self.dir)
        leftover = self.dir  # where the old output is after the swap
        if not self._target.exists():
            os.rename(self.dir, self._target)
        elif not _exchange(self.dir, self._target):
            _set_aside_and_rename(self.dir, self._target, self._old)
            leftover = self._old
        _sync_dir(self._target.parent)
        _remove(leftover)
        return sorted(self.out / name for name in entries if "/" not in name)

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        _remove(self.dir)


def _refusal(out: Path, command: str) -> str | None:
    """Why ``command`` may not replace ``out`` (a phrase after "--out: <out>"), or None."""
    if not out.exists():
        return None
    if not out.is_dir():
        return "exists and is not a folder"
    top = sorted(p.name for p in out.iterdir())
    if not top:
        return None
    marker = out / MARKER
    if not marker.is_file():
        if (out / "dataset.json").is_file():
            return "holds a dataset of 'rastergen generate'"
        return f"holds {_some(top)}, which no rastergen command wrote"
    try:
        meta = json.loads(marker.read_text(encoding="utf-8"))
        owner, listed = str(meta["command"]), set(meta["entries"])
    except (OSError, ValueError, KeyError, TypeError) as err:
        return f"holds an unreadable {MARKER} ({err})"
    if owner != command:
        return f"holds the output of 'rastergen {owner}'"
    extra = [name for name in _entries(out) if name not in listed]
    if extra:
        return (
            f"holds the output of 'rastergen {owner}' plus {_some(extra)}, which it did not write"
        )
    return None


def _entries(folder: Path) -> list[str]:
    """Every file and folder under ``folder`` (the marker left out) as sorted relative
    POSIX paths."""
    paths = folder.rglob("*")
    return sorted(p.relative_to(folder).as_posix() for p in paths if p.name != MARKER)


def _some(names: list[str]) -> str:
    """'a, b, c' or 'a, b, c and 4 more' (top-level entries first)."""
    names = sorted(names, key=lambda n: (n.count("/"), n))
    shown = ", ".join(names[:3])
    return shown if len(names) <= 3 else f"{shown} and {len(names) - 3} more"


def _recover(target: Path, old: Path) -> None:
    """Undo a set-aside commit that was killed between its two renames: ``target``
    missing and its old output whole in ``old``; put it back."""
    if not target.exists() and not target.is_symlink() and (old / MARKER).is_file():
        os.rename(old, target)


@functools.cache
def _renameat2() -> Callable[..., int] | None:
    """libc's ``renameat2`` (glibc 2.28 and later), or None where there is none."""
    try:
        func = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError, TypeError):
        return None
    func.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    func.restype = ctypes.c_int
    return func


def _exchange(a: Path, b: Path) -> bool:
    """Swap the folders ``a`` and ``b`` atomically; False where this system cannot
    (no ``renameat2``, an old kernel, a file system without ``RENAME_EXCHANGE``)."""
    renameat2 = _renameat2()
    if renameat2 is None:
        return False
    if renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    code = ctypes.get_errno()
    if code in _NO_EXCHANGE:
        return False
    raise OSError(code, f"{os.strerror(code)}: exchanging {a} and {b}")


def _set_aside_and_rename(new: Path, target: Path, old: Path) -> None:
    """Two renames: ``target`` -> ``old``, then ``new`` -> ``target``; the first is
    undone where the second fails."""
    os.rename(target, old)
    try:
        os.rename(new, target)
    except BaseException:
        os.rename(old, target)
        raise


def _sync_tree(folder: Path) -> None:
    """fsync every file and folder under ``folder``, so that the new output is on disk
    before it replaces the old one (a power loss then leaves one of them whole)."""
    for path in folder.rglob("*"):
        if path.is_file():
            fd = os.open(path, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
    for path in [folder, *(p for p in folder.rglob("*") if p.is_dir())]:
        _sync_dir(path)


def _sync_dir(folder: Path) -> None:
    """fsync a folder's own entry list (renames in it); a no-op where unsupported."""
    try:
        fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _remove(folder: Path) -> None:
    """Delete ``folder`` and everything under it, if it exists."""
    shutil.rmtree(folder, ignore_errors=True)
