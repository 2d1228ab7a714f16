"""The pytest plugin works where users run it: rastergen installed from its wheel
into a fresh virtual environment, a test file of theirs outside the source tree. The
test file is the README's example ("Testing your models"), run as it is written."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent

pytestmark = pytest.mark.gl

CHECK_INSTALL = """
import os
import rastergen


def test_rastergen_comes_from_the_fresh_environment():
    assert rastergen.__file__.startswith(os.environ["FRESH_VENV"]), rastergen.__file__
"""


def readme_example() -> str:
    text = (REPO / "README.md").read_text(encoding="utf-8")
    section = text.split("## Testing your models", 1)[1].split("\n## ", 1)[0]
    (code,) = re.findall(r"```python\n(.*?)```", section, re.S)
    return code


@pytest.fixture(scope="module")
def fresh_venv(tmp_path_factory) -> Path:
    """A new virtual environment holding rastergen's wheel; its dependencies come from
    this environment's site-packages (a path entry, so that its editable install of
    the source tree is not picked up: no .pth file of that folder is read)."""
    tmp = tmp_path_factory.mktemp("fresh")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
         "-w", str(tmp), str(REPO)],
        check=True, capture_output=True, timeout=300,
    )  # fmt: skip
    (wheel,) = tmp.glob("rastergen-*.whl")
    venv = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    python = venv / "bin" / "python"
    site = Path(
        subprocess.run(
            [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
            check=True, capture_output=True, text=True,
        ).stdout.strip()
    )  # fmt: skip
    with zipfile.ZipFile(wheel) as zf:  # a wheel installs by unpacking into site-packages
        zf.extractall(site)
    (site / "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n", encoding="utf-8")
    return venv


def test_the_readme_example_passes_in_a_fresh_environment(fresh_venv, tmp_path):
    (tmp_path / "test_detector.py").write_text(readme_example(), encoding="utf-8")
    (tmp_path / "test_install.py").write_text(CHECK_INSTALL, encoding="utf-8")
    env = {**os.environ, "FRESH_VENV": str(fresh_venv)}
    env.pop("PYTHONPATH", None)
    out = subprocess.run(
        [str(fresh_venv / "bin" / "python"), "-m", "pytest", "-q", "-p", "no:cacheprovider"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert out.returncode == 0, out.stdout[-4000:] + out.stderr[-4000:]
    assert "2 passed" in out.stdout


def test_the_plugin_reports_a_detector_that_misses(fresh_venv, tmp_path):
    """``assert_detects`` can fail: a detector that finds nothing fails, naming the
    recall it reached and the one it needed."""
    (tmp_path / "test_blind.py").write_text(
        "import numpy as np\n"
        "from rastergen.testing import assert_detects\n\n"
        "def test_blind(rastergen_testbed, rastergen_cameras):\n"
        "    frame = rastergen_testbed.render(rastergen_cameras[0])\n"
        "    assert_detects(np.zeros(frame['damage'].shape, bool), frame, 'crack', recall=0.5)\n",
        encoding="utf-8",
    )
    env = {**os.environ, "FRESH_VENV": str(fresh_venv)}
    out = subprocess.run(
        [str(fresh_venv / "bin" / "python"), "-m", "pytest", "-q", "-p", "no:cacheprovider"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert out.returncode == 1
    assert "crack: recall 0.000 (needed 0.5)" in out.stdout
