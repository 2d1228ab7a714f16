"""numpy's huge-page advice is off inside ``small_pages`` and as it was after, and the
command line and ``BuildingRun`` leave the caller's setting as they found it."""

from __future__ import annotations

from rastergen.cli import main
from rastergen.memory import set_huge_pages, small_pages


def test_small_pages_switches_the_advice_off_and_back():
    before = set_huge_pages(True)
    try:
        with small_pages():
            assert set_huge_pages(False) is False  # it was off inside
        assert set_huge_pages(True) is True  # and on again after
    finally:
        if before is not None:
            set_huge_pages(before)


def test_the_command_line_runs_without_huge_pages_and_restores_them(monkeypatch, capsys):
    import rastergen.cli as cli

    seen = []

    def presets(args):  # what the command sees while it runs
        seen.append(set_huge_pages(False))
        return 0

    monkeypatch.setattr(cli, "cmd_presets", presets)
    before = set_huge_pages(True)
    try:
        assert main(["presets"]) == 0
        assert seen == [False]  # off inside the command
        assert set_huge_pages(True) is True  # on again after
    finally:
        if before is not None:
            set_huge_pages(before)
