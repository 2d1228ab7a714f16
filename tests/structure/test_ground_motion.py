"""Ground motions: the .AT2 reader, FEMA P695 records, scaling, the stochastic generator
and response spectra against closed forms."""

from __future__ import annotations

import numpy as np
import pytest

from rastergen.errors import ConfigError
from rastergen.structure.ground_motion import (
    GroundMotion,
    fema_p695_record,
    kanai_tajimi,
    read_at2,
    response_spectrum,
    write_at2,
)

NGA_WEST2 = """PEER NGA STRONG MOTION DATABASE RECORD
Test event 2001, Test station, 090
ACCELERATION TIME SERIES IN UNITS OF G
NPTS=     7, DT=   .0100 SEC
  .1000000E-02  .2000000E-02 -.3000000E-02  .4000000E-01 -.5000000E-02
  .6000000E-02  .7000000E-02
"""

NGA_OLD = """PEER STRONG MOTION DATABASE RECORD. PROCESSING BY PACIFIC ENGINEERING.
OLD EVENT 1978, STATION, L1
ACCELERATION TIME HISTORY IN UNITS OF G
     7    0.0200    NPTS, DT
 0.1E-02 0.2E-02 -0.3E-02
 0.4E-01 -0.5E-02 0.6E-02 0.7E-02
"""


def test_reads_both_at2_header_layouts(tmp_path):
    for name, text, dt in (("new.AT2", NGA_WEST2, 0.01), ("old.AT2", NGA_OLD, 0.02)):
        p = tmp_path / name
        p.write_text(text)
        gm = read_at2(p)
        assert gm.dt == dt and len(gm.accel_g) == 7
        assert gm.accel_g[3] == pytest.approx(0.04) and gm.pga == pytest.approx(0.04)
        assert gm.duration == pytest.approx(6 * dt)


def test_at2_round_trip(tmp_path):
    rng = np.random.default_rng(3)
    gm = GroundMotion("round trip", 0.005, rng.normal(0, 0.1, 1003), "test")
    write_at2(gm, tmp_path / "x.AT2")
    back = read_at2(tmp_path / "x.AT2")
    assert back.dt == gm.dt and np.allclose(back.accel_g, gm.accel_g, rtol=1e-7, atol=1e-12)


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        (NGA_WEST2.replace("NPTS=     7", "NPTS=     9"), "NPTS=9 but the file holds 7"),
        (NGA_WEST2.replace("-.3000000E-02", "-.3OOE-02"), ":5: '-.3OOE-02' is not a number"),
        (NGA_WEST2.replace("NPTS=     7, DT=   .0100 SEC", "7 points"), ":4: expected 'NPTS"),
        (NGA_WEST2.replace("UNITS OF G", "UNITS OF CM/S/S"), ":3: expected acceleration in"),
        ("PEER\n", "not a PEER .AT2 file"),
    ],
)
def test_malformed_at2_names_file_and_line(tmp_path, text, needle):
    p = tmp_path / "bad.AT2"
    p.write_text(text)
    with pytest.raises(ConfigError) as info:
        read_at2(p)
    assert needle in str(info.value) and "bad.AT2" in str(info.value)
    assert info.value.exit_code == 2


def test_missing_at2_file(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        read_at2(tmp_path / "none.AT2")


def test_default_record_is_manjil_abbar():
    gm = fema_p695_record()  # the stand-in for Tabas 1978
    assert "Manjil" in gm.name and "Abbar" in gm.name
    assert gm.dt == pytest.approx(0.02) and gm.pga == pytest.approx(0.51, abs=0.01)
    b = fema_p695_record(component="b")
    assert "ABBAR--T" in b.name and not np.array_equal(b.accel_g[:100], gm.accel_g[:100])
    with pytest.raises(ConfigError, match="record: 99"):
        fema_p695_record(record=99)


def test_scaling_to_a_target_pga():
    gm = fema_p695_record().scaled_to_pga(1 / 6)
    assert gm.pga == pytest.approx(1 / 6)
    with pytest.raises(ConfigError, match="pga_g"):
        gm.scaled_to_pga(0.0)


def _ramped_sine(amplitude: float, period: float, dt: float = 0.005, seconds: float = 80.0):
    t = np.arange(0, seconds, dt)
    ramp = np.clip(t / 20.0, 0, 1)  # slow start: the transient stays small
    return GroundMotion("sine", dt, amplitude * ramp * np.sin(2 * np.pi / period * t), "test")


def test_response_spectrum_matches_the_steady_state_closed_form():
    a, tg, zeta = 0.1, 0.5, 0.05
    periods = np.array([0.2, 0.35, 0.5, 0.8, 1.5])
    psa = response_spectrum(_ramped_sine(a, tg), periods, zeta)
    r = periods / tg  # = omega / omega_n
    amplification = 1 / np.sqrt((1 - r**2) ** 2 + (2 * zeta * r) ** 2)
    np.testing.assert_allclose(psa, a * amplification, rtol=0.03)


def test_very_stiff_oscillators_follow_the_ground():
    gm = fema_p695_record()
    assert response_spectrum(gm, np.array([0.005]))[0] == pytest.approx(gm.pga, rel=0.02)


def test_kanai_tajimi_is_seeded_scaled_and_filtered():
    a = kanai_tajimi(np.random.default_rng(7), pga_g=0.25)
    b = kanai_tajimi(np.random.default_rng(7), pga_g=0.25)
    c = kanai_tajimi(np.random.default_rng(8), pga_g=0.25)
    assert np.array_equal(a.accel_g, b.accel_g) and not np.array_equal(a.accel_g, c.accel_g)
    assert a.pga == pytest.approx(0.25)
    # envelope: quiet start, strong phase, decay
    t = a.time
    rms = lambda lo, hi: np.sqrt(np.mean(a.accel_g[(t >= lo) & (t < hi)] ** 2))  # noqa: E731
    assert rms(0, 0.5) < 0.2 * rms(3, 12) and rms(25, 30) < 0.3 * rms(3, 12)
    # the ground filter: most energy near its 2.5 Hz, little above 10 Hz
    spec = np.abs(np.fft.rfft(a.accel_g)) ** 2
    f = np.fft.rfftfreq(len(a.accel_g), a.dt)
    band = lambda lo, hi: spec[(f >= lo) & (f < hi)].sum()  # noqa: E731
    assert band(1.5, 4.0) > band(10.0, 20.0) * 3


def test_motion_from_the_config(tmp_path):
    from rastergen.spec import parse_config
    from rastergen.structure.ground_motion import motion_from_spec

    def motion(gm: dict):
        cfg = parse_config({"building": {}, "structure": {"ground_motion": gm}})
        return motion_from_spec(
            cfg.structure.ground_motion, cfg.building_seeds().child("ground_motion"), tmp_path
        )

    default = motion({})
    assert "Manjil" in default.name and default.pga == pytest.approx(0.2)
    (tmp_path / "tabas.AT2").write_text(NGA_WEST2)
    own = motion({"source": "file", "file": "tabas.AT2", "pga_g": 0.25})
    assert own.pga == pytest.approx(0.25) and len(own.accel_g) == 7
    a = motion({"source": "stochastic", "pga_g": 1 / 6})
    assert a.pga == pytest.approx(1 / 6)
    assert np.array_equal(a.accel_g, motion({"source": "stochastic", "pga_g": 1 / 6}).accel_g)
    with pytest.raises(ConfigError, match=r"structure\.ground_motion\.pga_g"):
        motion({"pga_g": 0})
    with pytest.raises(ConfigError, match="required for source: file"):
        motion({"source": "file"})
