"""The wheel carries the shaders and bundled configs, and finds them when installed."""

import subprocess
import sys
import zipfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def test_wheel_ships_shaders_and_configs(tmp_path):
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(tmp_path),
            str(REPO),
        ],
        check=True,
        capture_output=True,
        timeout=300,
    )
    (wheel,) = tmp_path.glob("rastergen-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    assert "rastergen/_data/shaders/preview.glsl" in names
    assert "rastergen/_data/shaders/common/color.glsl" in names
    assert "rastergen/_data/configs/default.yaml" in names
    assert "rastergen/_data/configs/families/corner.yaml" in names
    assert sum(n.startswith("rastergen/_data/configs/buildings/") for n in names) == 12
    # installed from the wheel alone (no source tree on sys.path), data is found
    target = tmp_path / "site"
    with zipfile.ZipFile(wheel) as zf:
        zf.extractall(target)
    code = (
        "from rastergen.resources import data_dir; d = data_dir('shaders'); "
        "assert '_data' in str(d), d; print((d / 'preview.glsl').is_file())"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env={"PYTHONPATH": str(target)},
        check=True,
    )
    assert out.stdout.strip() == "True"
