"""The proper scores (frozenlab.calibration.score): the properties a score of a setting's seeds
against one report number must have, and the CRPS against numpy by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from frozenlab.calibration.score import crps, log_score, number_score, setting_score

RNG = np.random.default_rng(26)
SEEDS = RNG.normal(0.0, 1.0, 20)


@pytest.mark.parametrize("score", [crps, log_score])
@pytest.mark.parametrize("tau", [0.0, 0.3])
def test_moving_the_ensemble_away_from_y_never_improves_it(score, tau):
    symmetric = np.concatenate([SEEDS[:10], -SEEDS[:10]])  # centred on y = 0, as its median
    values = [score(symmetric + shift, 0.0, tau) for shift in np.linspace(0, 5, 26)]
    assert all(b >= a - 1e-12 for a, b in zip(values, values[1:], strict=False))
    values = [score(symmetric - shift, 0.0, tau) for shift in np.linspace(0, 5, 26)]
    assert all(b >= a - 1e-12 for a, b in zip(values, values[1:], strict=False))


@pytest.mark.parametrize("score", [crps, log_score])
def test_widening_an_ensemble_centred_on_y_beyond_tau_worsens_it(score):
    tau = 0.5
    centred = SEEDS - SEEDS.mean()
    centred /= centred.std()
    values = [score(width * centred, 0.0, tau) for width in (1.0, 2.0, 4.0, 8.0)]
    assert values == sorted(values) and values[0] < values[-1]


@pytest.mark.parametrize("score", [crps, log_score])
def test_a_tight_ensemble_half_a_point_off_beats_a_wide_one_five_points_off(score):
    y = 0.90
    tight = 0.905 + 0.002 * RNG.standard_normal(20)
    wide = 0.85 + 0.08 * RNG.standard_normal(20)
    assert score(tight, y) < score(wide, y)


def test_a_change_of_unit_adds_a_constant_to_the_log_score_and_scales_the_crps():
    a, b, y = SEEDS, 0.5 * SEEDS + 0.7, 0.4
    for unit in (100.0, 0.01):
        shift = log_score(a * unit, y * unit) - log_score(a, y)
        assert shift == pytest.approx(math.log(unit))
        assert log_score(b * unit, y * unit) - log_score(b, y) == pytest.approx(shift)
        assert crps(a * unit, y * unit) == pytest.approx(unit * crps(a, y))
        # the ranking of two settings is the same in either unit
        assert (log_score(a * unit, y * unit) < log_score(b * unit, y * unit)) == \
            (log_score(a, y) < log_score(b, y))


def test_crps_by_hand():
    x = np.array([0.1, 0.4, 0.7])
    y = 0.3
    by_hand = np.mean(np.abs(x - y)) - 0.5 * np.mean(np.abs(x[:, None] - x[None, :]))
    assert crps(x, y) == pytest.approx(by_hand)
    # tau smooths: the convolved ensemble at tau -> 0 is the plain one
    assert crps(x, y, 1e-9) == pytest.approx(by_hand, abs=1e-6)


def test_never_is_a_mixture_and_lengths_are_categories():
    values = np.array([100.0, 120.0, np.nan, 110.0])  # one seed of four never
    p_never = (1 + 0.5) / 5
    assert number_score("episodes", None, values) == pytest.approx(-math.log(p_never))
    mixed = number_score("episodes", 110.0, values)
    assert mixed == pytest.approx(-math.log(1 - p_never)
                                  + log_score(np.log([100, 120, 110]), math.log(110)))
    # more seeds that never: a never scores better, a number worse
    more = np.array([100.0, np.nan, np.nan, 110.0])
    assert number_score("episodes", None, more) < number_score("episodes", None, values)
    lengths = np.array([18, 18, 20, np.nan])
    assert number_score("length", 18, lengths) < number_score("length", 20, lengths) < \
        number_score("length", 22, lengths)
    assert number_score("length", None, lengths) == pytest.approx(
        -math.log((1 + 0.5) / (4 + 0.5 * 3)))
    total = setting_score([("ratio", 0.9, SEEDS * 0.01 + 0.9), ("length", 18, lengths)])
    assert total == pytest.approx(number_score("ratio", 0.9, SEEDS * 0.01 + 0.9)
                                  + number_score("length", 18, lengths))
