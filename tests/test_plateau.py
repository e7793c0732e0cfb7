"""The report's "episode number" as the onset of a plateau (``metrics.episodes_to_plateau``)
and its cross-check, the change point of the cumulative falls: against traces worked out by
hand, a run that learns nothing, and in distribution, where training longer must not move it
(the old last-passage reading, ``episodes_to_stable``, grows with the training length)."""

from __future__ import annotations

import numpy as np
import pytest

from frozenlab import metrics, train
from frozenlab.model import FAIL, GOAL

G, F = GOAL, FAIL
W = metrics.PLATEAU_WINDOW


@pytest.mark.parametrize("s", [1, 2, 50, 101, 777, 2500])
def test_falls_then_reaches_from_episode_s_reads_in_s_to_s_plus_w(s):
    """All falls to episode s - 1, all reaches from s (3000 episodes): the plateau is 1, so the
    reading is the first window (ending at e >= W) with 90 of its 100 episodes reaching:
    e = max(W, s + 89)."""
    outcomes = np.array([F] * (s - 1) + [G] * (3000 - s + 1))
    e = metrics.episodes_to_plateau(outcomes)
    assert metrics.plateau_share(outcomes) == 1.0
    assert e == max(W, s - 1 + 90)
    assert s <= e <= s + W or (s < W and e == W)


def test_a_run_that_learns_nothing_never_reads():
    assert metrics.episodes_to_plateau(np.full(3000, F)) is None
    # 2% reaching, spread evenly: a plateau of 0.02, under the floor of 0.05
    outcomes = np.full(3000, F)
    outcomes[::50] = G
    assert metrics.plateau_share(outcomes) == pytest.approx(0.02)
    assert metrics.episodes_to_plateau(outcomes) is None
    # fewer episodes than the window
    assert metrics.episodes_to_plateau(np.full(W - 1, G)) is None


def test_the_plateau_is_the_last_max_10_percent_or_500_episodes():
    # 10,000 episodes: the last 1000; reaching in 600 of them
    outcomes = np.full(10_000, G)
    outcomes[-1000:-400] = F
    assert metrics.plateau_share(outcomes) == pytest.approx(0.4)
    # 2000 episodes: the last 500 (10% would be 200)
    outcomes = np.full(2000, F)
    outcomes[-250:] = G
    assert metrics.plateau_share(outcomes) == pytest.approx(0.5)
    # 300 episodes: all of them
    assert metrics.plateau_share(np.array([G, F, F] * 100)) == pytest.approx(1 / 3)


def test_a_plateau_below_one_sets_the_level():
    """Plateau 0.5 (G, F alternating after 1000 falls): the level is 0.9 × 0.5 = 0.45 of the
    window, 45 of 100; the window ending at e holds (e - 1000) / 2 reaches, rounded down."""
    outcomes = np.array([F] * 1000 + [G, F] * 1000)
    assert metrics.plateau_share(outcomes) == 0.5
    # first e with floor((e - 1000 + 1) / 2) >= 45: e - 999 >= 90, e = 1089
    assert metrics.episodes_to_plateau(outcomes) == 1089
    assert metrics.episodes_to_plateau(outcomes, window=10, level=1.0) == 1009


@pytest.mark.parametrize("window,level,what", [(0, 0.9, "window"), (True, 0.9, "window"),
                                               (10, 0.0, "level"), (10, 1.5, "level")])
def test_bad_parameters_are_named(window, level, what):
    with pytest.raises(ValueError, match=what):
        metrics.episodes_to_plateau(np.full(20, G), window=window, level=level)


def test_the_change_point_of_the_cumulative_falls_by_hand():
    # falls up to episode 300, then reaches: the curve bends at 300
    outcomes = np.array([F] * 300 + [G] * 700)
    assert metrics.falls_change_point(outcomes) == 300
    # falls every other episode for 400, then one in ten (the first at 401): 260 falls in
    # 1000, a chord of slope 0.26; above it by 200 - 104 = 96 at 400, 201 - 104.26 = 96.74
    # at 401 (a fall), less after: the bend read at 401
    outcomes = np.array([F, G] * 200 + ([F] + [G] * 9) * 60)
    assert metrics.falls_change_point(outcomes) == 401
    assert metrics.falls_change_point(np.full(50, G)) is None  # no falls
    # falls only at the end: the curve stays under its chord
    assert metrics.falls_change_point(np.array([G] * 50 + [F] * 50)) is None


#: The issue's run: Q-learning on 4x4 with constant ε and α (the fitted 4x4 setting), with
#: no step limit.
CONSTANT = dict(gamma=1.0, alpha=0.1, epsilon=0.1, q_init=0.0, max_steps=None, step_cap=10_000)


def test_training_longer_does_not_move_the_plateau_onset():
    """Over 50 seeds the median reading at 3000 and at 10,000 episodes (the first 3000 of both
    the same episodes) differs by at most max(W, 10% of the 3000-episode median); the old
    reading, a last passage, grows with the length."""
    def readings(episodes):
        runs = [train("q_learning", "4x4", episodes=episodes, seed=s, **CONSTANT).outcomes
                for s in range(50)]
        onset = [metrics.episodes_to_plateau(o) for o in runs]
        stable = [metrics.episodes_to_stable(o) for o in runs]
        return (np.median([np.inf if x is None else x for x in onset]),
                np.median([np.inf if x is None else x for x in stable]))

    (short, stable_short), (long, stable_long) = readings(3000), readings(10_000)
    assert np.isfinite(short) and np.isfinite(long)
    assert abs(long - short) <= max(W, 0.1 * short), (short, long)
    assert stable_long > 5 * stable_short  # what the old reading does


def test_the_summary_records_the_reading_and_its_parameters():
    run = train("q_learning", "4x4", episodes=600, seed=3, **CONSTANT)
    s = run.summary()
    assert s["episodes_to_plateau"] == metrics.episodes_to_plateau(run.outcomes)
    assert s["plateau"] == metrics.plateau_share(run.outcomes)
    assert (s["plateau_window"], s["plateau_level"]) == (W, metrics.PLATEAU_LEVEL)
    assert s["falls_change_point"] == metrics.falls_change_point(run.outcomes)
    assert s["episodes_to_stable"] == metrics.episodes_to_stable(run.outcomes)


def test_a_directory_stored_before_the_plateau_reads_it_from_its_full_traces(tmp_path):
    """Runs whose stored summaries lack the plateau keys (a directory written before them)
    get them from their stored outcomes when the study kept full traces; runs kept as binned
    curves have none to read them from, and the report's tables compare the report's episode
    number with the old reading there, so labelled."""
    from frozenlab.report.table_data import build_tables
    from frozenlab.study.config import parse_study
    from frozenlab.study.load import PLATEAU_KEYS
    from frozenlab.study.runner import run_study
    from frozenlab.study.store import RUNS, load_results, read_batch, write_batch

    text = ('target = "report"\nseeds = 3\nalgorithms = ["q_learning"]\n[[lakes]]\n'
            'map = "4x4"\nepisodes = 700\n')
    fresh = {}
    for traces in ("full", "binned"):
        out = tmp_path / traces
        run_study(parse_study(f'traces = "{traces}"\n' + text), out, workers=1, progress=False)
        fresh[traces] = load_results(out)
        for path in sorted((out / RUNS).glob("*.parquet")):  # as written before the plateau
            records = read_batch(path)
            for r in records:
                r["summary"] = {k: v for k, v in r["summary"].items() if k not in PLATEAU_KEYS}
            path.unlink()
            write_batch(out, records)
    full, binned = load_results(tmp_path / "full"), load_results(tmp_path / "binned")
    for key in PLATEAU_KEYS:
        assert full[key].tolist() == fresh["full"][key].tolist(), key
    assert binned["episodes_to_plateau"].isna().all()
    tables = build_tables(binned)
    compared = tables[tables["report"].notna() & tables["metric"].str.startswith("episodes")]
    assert set(compared["metric"]) == {"episodes_to_stable"}
    assert compared["label"].str.contains("old reading").all()
    tables = build_tables(full)
    compared = tables[tables["report"].notna() & tables["metric"].str.startswith("episodes")]
    assert set(compared["metric"]) == {"episodes_to_plateau"}
