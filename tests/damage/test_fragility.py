"""Damage states and parameters: statistics against the configured distributions."""

import itertools

import numpy as np
import pytest
from scipy import stats

from rastergen.damage.fragility import (
    exceedance,
    sample_parameters,
    sample_state,
    state_probabilities,
)
from rastergen.errors import ConfigError
from rastergen.seeding import Seeds
from rastergen.spec import parse_config
from rastergen.spec.damage import DamageOptions

OPTS = DamageOptions()


def test_exceedance_is_the_corrected_eq_7():
    f = OPTS.fragility
    at_medians = exceedance(f, np.array(f.medians))
    np.testing.assert_allclose(np.diag(at_medians), 0.5)  # Phi(0) at each median
    assert (np.diff(exceedance(f, np.geomspace(1e-4, 0.05, 50)), axis=0) >= 0).all()  # rising
    p = state_probabilities(f, 0.003)
    assert p.sum() == pytest.approx(1) and (p >= 0).all()


@pytest.mark.parametrize("drift", [0.001, 0.0025, 0.006])
def test_sampled_states_follow_the_fragility(drift):
    n = 4000
    root = Seeds(5).child("test", drift)
    states = [sample_state(OPTS.fragility, drift, root.child("c", k).rng()) for k in range(n)]
    counts = np.bincount(states, minlength=4)
    expected = state_probabilities(OPTS.fragility, drift) * n
    keep = expected > 5  # chi-square needs populated cells
    _, pvalue = stats.chisquare(
        counts[keep], expected[keep] * counts[keep].sum() / expected[keep].sum()
    )
    assert pvalue > 0.01


def test_share_of_damaged_components_rises_with_drift():
    shares = []
    for drift in (0.0005, 0.001, 0.002, 0.004, 0.008):
        rngs = [Seeds(9).child("c", k).rng() for k in range(500)]
        shares.append(np.mean([sample_state(OPTS.fragility, drift, r) >= 1 for r in rngs]))
    assert all(a < b for a, b in itertools.pairwise(shares))


@pytest.mark.parametrize("state", [1, 2, 3])
def test_parameter_medians_and_dispersions_match_table_4(state):
    n = 3000
    draws = [sample_parameters(OPTS, state, Seeds(2).child("p", state, k).rng()) for k in range(n)]
    widths = np.log([d.crack_width_mm for d in draws])
    table = OPTS.parameters.crack_width_mm
    mu, beta = np.log(table.median[state]), table.dispersion[state]
    assert widths.mean() == pytest.approx(mu, abs=4 * beta / np.sqrt(n))
    assert widths.std() == pytest.approx(beta, rel=0.06)
    radii = np.log([d.spall_radius_ratio for d in draws])
    sr = OPTS.parameters.spall_radius_ratio
    assert np.median(radii) == pytest.approx(np.log(sr.median[state]), abs=0.05)
    rebar = np.mean([d.exposed_rebar for d in draws])
    p = OPTS.rebar_probability[state]
    assert rebar == pytest.approx(p, abs=4 * np.sqrt(max(p * (1 - p), 1e-9) / n) + 1e-9)


def test_ds0_has_hairline_cracks_and_no_spalls():
    d = [sample_parameters(OPTS, 0, Seeds(3).child(k).rng()) for k in range(500)]
    assert np.median([x.crack_width_mm for x in d]) < 0.05
    assert not any(x.exposed_rebar for x in d)
    assert np.median([x.crack_count for x in d]) == 0


def test_same_stream_same_draws():
    a = sample_parameters(OPTS, 2, Seeds(1).child("wall/south/s1/b0").rng())
    b = sample_parameters(OPTS, 2, Seeds(1).child("wall/south/s1/b0").rng())
    c = sample_parameters(OPTS, 2, Seeds(1).child("wall/south/s1/b1").rng())
    assert a == b and a != c


@pytest.mark.parametrize(
    ("damage", "needle"),
    [
        ({"fragility": {"medians": [0.0025, 0.00125, 0.0082]}}, "damage.fragility.medians"),
        ({"fragility": {"dispersions": [0.5, -0.1, 0.5]}}, "damage.fragility.dispersions.1"),
        (
            {
                "parameters": {
                    "crack_width_mm": {"median": [0.01, -2, 3, 5], "dispersion": [1, 1, 1, 1]}
                }
            },
            "damage.parameters.crack_width_mm.median.1",
        ),
        ({"rebar_probability": [0, 0, 1.5, 0.5]}, "damage.rebar_probability.2"),
    ],
)
def test_bad_damage_options_name_the_field(damage, needle):
    with pytest.raises(ConfigError) as info:
        parse_config({"building": {}, "damage": damage})
    assert needle in str(info.value)
