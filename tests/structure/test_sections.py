import pytest

from rastergen.structure.sections import reinforce


def test_reinforcement_after_eqs_4_to_6():
    r = reinforce(0.45, 0.35, 0.04, 41.36, 420.0)
    d = 0.45 - 0.04
    rho = 0.85 * 0.85 * 0.3 * 41.36 / 420.0  # Eq. 5
    assert r.rho == pytest.approx(rho) and rho == pytest.approx(0.02134, rel=1e-3)
    assert r.area_total == pytest.approx(rho * 0.35 * d)  # Eq. 4
    assert r.area_per_face * 2 == pytest.approx(r.area_total)
    assert r.tie_spacing == pytest.approx(max(0.1, d / 3))
    # Eq. 6 in psi and inches, converted by hand: 3 sqrt(f'c) b s / f_y
    fc_psi, fy_psi = 41.36 * 145.0377, 420.0 * 145.0377
    b_in, s_in = 0.35 / 0.0254, r.tie_spacing / 0.0254
    av_in2 = 3 * fc_psi**0.5 * b_in * s_in / fy_psi
    assert r.tie_area == pytest.approx(av_in2 * 0.0254**2, rel=1e-6)
