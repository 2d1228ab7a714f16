"""``Staging``: an output folder replaced as one step (atomic swap or set-aside
fallback), refused when it holds something else, whole after a crash at any point."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from collections.abc import Callable
from pathlib import Path

import pytest

from rastergen import __version__
from rastergen.dataset import staging
from rastergen.dataset.staging import MARKER, Staging
from rastergen.errors import ConfigError

OLD = {"a.txt": b"old a", "preview/a.png": b"old preview", "gone.txt": b"only in the old"}
NEW = {"a.txt": b"new a", "preview/b.png": b"new preview", "masks/m.npz": b"new mask"}


def snapshot(folder: Path) -> dict[str, bytes | None]:
    """Every entry under ``folder``, hidden ones included: relative path -> bytes
    (None for a folder)."""
    return {
        p.relative_to(folder).as_posix(): (p.read_bytes() if p.is_file() else None)
        for p in sorted(folder.rglob("*"))
    }


def files(folder: Path) -> dict[str, bytes]:
    """The files under ``folder`` but the marker."""
    return {k: v for k, v in snapshot(folder).items() if v is not None and k != MARKER}


def write(stage: Staging, content: dict[str, bytes]) -> None:
    for name, data in content.items():
        stage.path(name).parent.mkdir(parents=True, exist_ok=True)
        stage.path(name).write_bytes(data)


def make(out: Path, content: dict[str, bytes], command: str = "render") -> list[Path]:
    with Staging(out, command) as stage:
        write(stage, content)
        return stage.commit()


def hidden(parent: Path) -> list[str]:
    return sorted(p.name for p in parent.iterdir() if p.name.startswith("."))


@pytest.fixture(params=["exchange", "set-aside"])
def swap(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """Each test twice: with renameat2(RENAME_EXCHANGE) and with the fallback where the
    system has none; yields the names of the swaps that ran."""
    used: list[str] = []
    real = staging._exchange

    def exchange(a: Path, b: Path) -> bool:
        done = request.param == "exchange" and real(a, b)
        used.append("exchange" if done else "set-aside")
        return done

    monkeypatch.setattr(staging, "_exchange", exchange)
    return used


def test_first_commit_renames_the_staging_folder_into_place(tmp_path: Path) -> None:
    out = tmp_path / "out"
    written = make(out, NEW)
    assert files(out) == NEW
    assert written == [out / "a.txt", out / "masks", out / "preview"]
    marker = json.loads((out / MARKER).read_text())
    assert marker["command"] == "render" and marker["rastergen"] == __version__
    assert marker["entries"] == ["a.txt", "masks", "masks/m.npz", "preview", "preview/b.png"]
    assert hidden(tmp_path) == []


def test_the_swap_keeps_the_old_output_whole_until_commit(tmp_path: Path, swap: list[str]) -> None:
    out = tmp_path / "out"
    make(out, OLD)
    before = snapshot(out)
    with Staging(out, "render") as stage:
        write(stage, NEW)
        assert snapshot(out) == before  # all new files written, the old output untouched
        stage.commit()
    assert files(out) == NEW  # nothing of the old output left
    assert json.loads((out / MARKER).read_text())["entries"] == sorted(
        ["a.txt", "masks", "masks/m.npz", "preview", "preview/b.png"]
    )
    assert hidden(tmp_path) == []
    assert swap == [swap[0]] and swap[0] in ("exchange", "set-aside")


def test_the_atomic_exchange_is_used_on_linux(tmp_path: Path) -> None:
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    (a / "x").write_text("in a")
    if not staging._exchange(a, b):
        pytest.skip("no renameat2(RENAME_EXCHANGE) on this system")
    assert (b / "x").read_text() == "in a" and not (a / "x").exists()


def test_an_empty_folder_is_replaced(tmp_path: Path, swap: list[str]) -> None:
    out = tmp_path / "out"
    out.mkdir()
    make(out, NEW)
    assert files(out) == NEW and hidden(tmp_path) == []


def test_a_failed_run_leaves_the_old_output_as_it_was(tmp_path: Path) -> None:
    out = tmp_path / "out"
    make(out, OLD)
    before = snapshot(out)
    with pytest.raises(RuntimeError), Staging(out, "render") as stage:
        write(stage, NEW)
        raise RuntimeError("the renderer failed")
    assert snapshot(out) == before and hidden(tmp_path) == []


def _another_command(out: Path) -> None:
    make(out, OLD, command="building")


def _user_files(out: Path) -> None:
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    (out / "data").mkdir()
    (out / "data" / "x.csv").write_text("1,2")


def _own_output_plus_a_user_file(out: Path) -> None:
    make(out, OLD)
    (out / "preview" / "mine.png").write_bytes(b"a user's file")


def _bad_marker(out: Path) -> None:
    out.mkdir()
    (out / MARKER).write_text("{not json")


def _dataset(out: Path) -> None:
    out.mkdir()
    (out / "dataset.json").write_text("{}")


REFUSED: dict[str, tuple[Callable[[Path], None], str]] = {
    "another command's output": (_another_command, "holds the output of 'rastergen building'"),
    "a user's files": (_user_files, "holds data, notes.txt, which no rastergen command wrote"),
    "own output plus a user's file": (_own_output_plus_a_user_file, "plus preview/mine.png"),
    "an unreadable marker": (_bad_marker, f"holds an unreadable {MARKER}"),
    "a dataset": (_dataset, "holds a dataset of 'rastergen generate'"),
}


@pytest.mark.parametrize("case", REFUSED, ids=list(REFUSED))
def test_a_folder_holding_something_else_is_refused_before_any_work(
    tmp_path: Path, case: str
) -> None:
    prepare, needle = REFUSED[case]
    out = tmp_path / "out"
    prepare(out)
    before = snapshot(out)
    with pytest.raises(ConfigError) as err:
        Staging(out, "render")
    message = str(err.value)
    assert str(out) in message and needle in message
    assert "'rastergen render' writes only into a missing or empty folder" in message
    assert err.value.exit_code == 2
    assert snapshot(out) == before and hidden(tmp_path) == []


def test_a_file_as_out_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.write_text("a file")
    with pytest.raises(ConfigError, match="exists and is not a folder"):
        Staging(out, "render")
    assert out.read_text() == "a file"


def test_a_file_dropped_into_out_during_the_run_stops_the_commit(tmp_path: Path) -> None:
    out = tmp_path / "out"
    make(out, OLD)
    with pytest.raises(ConfigError, match=r"plus late\.txt"), Staging(out, "render") as stage:
        write(stage, NEW)
        (out / "late.txt").write_text("arrived while the run worked")
        stage.commit()
    assert files(out) == {**OLD, "late.txt": b"arrived while the run worked"}
    assert hidden(tmp_path) == []


def test_a_symlinked_out_stays_a_link_to_the_new_output(tmp_path: Path) -> None:
    real, link = tmp_path / "real", tmp_path / "link"
    make(real, OLD)
    link.symlink_to(real)
    written = make(link, NEW)
    assert link.is_symlink() and files(real) == NEW
    assert written[0] == link / "a.txt" and hidden(tmp_path) == []


CRASH = """
import os, sys
from pathlib import Path
from rastergen.dataset import staging

out, point = Path(sys.argv[1]), sys.argv[2]
real_exchange, real_rename = staging._exchange, os.rename
renames = []

def exchange(a, b):
    if point == "after the exchange":
        real_exchange(a, b)
        os._exit(9)
    return False  # the set-aside fallback

def rename(a, b):
    real_rename(a, b)
    renames.append(b)
    if point == f"after set-aside rename {len(renames)}":
        os._exit(9)

staging._exchange, os.rename = exchange, rename
with staging.Staging(out, "render") as stage:
    for name, data in {NEW}.items():
        stage.path(name).parent.mkdir(parents=True, exist_ok=True)
        stage.path(name).write_bytes(data)
    stage.commit()
"""


@pytest.mark.parametrize(
    ("point", "whole"),
    [
        ("after the exchange", NEW),
        ("after set-aside rename 1", None),  # out missing: the old output in .out.old
        ("after set-aside rename 2", NEW),
    ],
)
def test_a_run_killed_during_the_commit_leaves_one_output_whole(
    tmp_path: Path, point: str, whole: dict[str, bytes] | None
) -> None:
    out = tmp_path / "out"
    make(out, OLD)
    script = textwrap.dedent(CRASH).replace("{NEW}", repr(NEW))
    proc = subprocess.run(
        [sys.executable, "-c", script, str(out), point], capture_output=True, timeout=60
    )
    assert proc.returncode == 9, proc.stderr.decode()
    if whole is None:
        assert not out.exists() and files(tmp_path / ".out.old") == OLD
        assert files(tmp_path / ".out.partial") == NEW
    else:
        assert files(out) == whole and hidden(tmp_path)  # the old output not yet deleted
    # the next run puts the old output back if it was set aside, then replaces it
    assert files(Staging(out, "render").out) == (OLD if whole is None else whole)
    third = {"third.txt": b"third run"}
    make(out, third)
    assert files(out) == third and hidden(tmp_path) == []
