"""Worker processes: what they write to stdout and stderr goes to the log, not the terminal."""

from __future__ import annotations

import logging
import os

from rastergen.spec import BuildingSpec
from rastergen.structure.frame2d import analyse_elastic, frame_model
from rastergen.structure.worker import in_worker


def _worker_lines(caplog) -> list[str]:
    return [r.getMessage() for r in caplog.records if r.name == "rastergen.structure.worker"]


def test_worker_output_goes_to_the_debug_log(capfd, caplog):
    caplog.set_level(logging.DEBUG, logger="rastergen")
    # a shell writing to the worker's file descriptors 1 and 2, as C++ code does
    assert in_worker(os.system, "echo to-stdout; echo to-stderr >&2") == 0
    out, err = capfd.readouterr()
    assert "to-std" not in out + err
    assert _worker_lines(caplog) == ["system: to-stdout", "system: to-stderr"]
    assert all(r.levelno == logging.DEBUG for r in caplog.records if "to-std" in r.getMessage())


def test_opensees_chatter_stays_off_the_terminal(capfd, caplog):
    caplog.set_level(logging.DEBUG, logger="rastergen")
    model = frame_model(BuildingSpec.model_validate({"stories": 1}), "x")
    assert analyse_elastic(model, 1).periods[0] > 0
    out, err = capfd.readouterr()
    assert "Terminating" not in out + err
    assert any("Process 0 Terminating" in s for s in _worker_lines(caplog))
