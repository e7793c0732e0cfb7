"""The report's sensitivity figures of a grid study: setting ids read back into their labels (as
the study's config writes them), the plan's points and held-at-best values on constructed
results whose answers are computed here with numpy, and the figures drawn as PNGs."""

from __future__ import annotations

import io
import itertools

import numpy as np
import pandas as pd
import pytest
from PIL import Image

from frozenlab.metrics import bootstrap_ci
from frozenlab.report import figures as fig_mod
from frozenlab.report import sensitivity as sens
from frozenlab.report.plan import file_stem as _safe
from frozenlab.study import config

PNG = b"\x89PNG\r\n\x1a\n"

GRID_STUDY = """
name = "grid"
seeds = 2
algorithms = ["mc", "sarsa", "q_learning"]

[[lakes]]
map = "4x4"
episodes = [300, 600]
max_steps = [100, "none"]

[environments]
original = {}
slippery = { slip = [0.1] }

[hyperparameters.default]
gamma = [0.9, 1.0]
epsilon = [{ kind = "constant", start = 0.1 },
           { kind = "linear", start = 1.0, end = 0.01, episodes = "50%" },
           "exponential:1:0.999:0.01"]
q_init = [0.0, 1e-05]

[hyperparameters.mc]
alpha = ["visit_count", { kind = "linear", start = 0.5, end = 0.05, episodes = "100%" },
         { kind = "visit_count", power = 0.8 }]
first_visit = [true, false]

[hyperparameters.sarsa]
alpha = ["0.1", "linear:0.5:0.05:3000"]
"""


@pytest.fixture(scope="module")
def study():
    return config.parse_study(GRID_STUDY)


# ---------------------------------------------------------------------------- setting ids
def test_axes_are_the_configs():
    assert sens.AXES == config.AXES


def test_parse_setting_reads_back_every_id_of_a_real_grid(study):
    entries = [s for entry in study.settings for s in entry["settings"]]
    assert len(entries) == 2 * 2 * 2 * 3 * 2 * (3 * 2 + 2 + 1)  # mc, sarsa, q_learning
    seen = set()
    for s in entries:
        labels = sens.parse_setting(s["setting"])
        assert labels == s["labels"]
        assert list(labels) == list(s["labels"])  # the id's (AXES) order
        assert ",".join(f"{k}={v}" for k, v in labels.items()) == s["setting"]
        seen.update(labels.values())
    # labels of every kind: schedules with shares, a "none" step limit, booleans, 1e-05
    for label in ("linear:1:0.01:50%", "visit_count", "visit_count:0.8", "none", "false",
                  "1e-05", "1", "exponential:1:0.999:0.01", "linear:0.5:0.05:3000"):
        assert label in seen
    assert sens.parse_setting("default") == {}


@pytest.mark.parametrize("bad", ["", "alpha", "alpha=0.1,", "alpha=0.1,alpha=0.2", "=0.1",
                                 "alpha=", "alpha==0.1", None, 3, float("nan")])
def test_parse_setting_refuses_malformed_ids(bad):
    with pytest.raises(ValueError, match="^setting: "):
        sens.parse_setting(bad)


def test_file_stems_are_the_reports():
    for parts in (("4x4", "original"), ("random10x10-3", "slippery[slip=0.1]"), ("a b", "")):
        assert sens._stem(*parts) == _safe(*parts)


# ---------------------------------------------------------------------------- constructed results
SEEDS = 3
EPISODES = ("100", "200")
EPS = ("constant:0.1", "linear:1:0.01:50%")
ALPHAS = ("0.1", "0.5", "1")
GAMMAS = ("0.9", "0.99")


def _base(algorithm, episodes, eps, alpha, gamma) -> float:
    """The mean ratio of reaching of a setting. SARSA: 200 episodes is best with the constant
    ε at γ 0.9 and with the linear ε at γ 0.99, 100 episodes otherwise; Q-learning (no α or γ
    axis): 100 episodes with the constant ε, 200 with the linear one."""
    if algorithm == "sarsa":
        long_best = (eps == EPS[0]) == (gamma == GAMMAS[0])
        bonus = 0.2 if (episodes == EPISODES[1]) == long_best else 0.0
        return 0.1 + 0.15 * ALPHAS.index(alpha) + 0.1 * EPS.index(eps) + bonus
    bonus = 0.3 if (episodes == EPISODES[1]) == (eps == EPS[1]) else 0.0
    return 0.2 + bonus + 0.05 * EPS.index(eps)


def _rows():
    rows = []
    for episodes, eps, alpha, gamma in itertools.product(EPISODES, EPS, ALPHAS, GAMMAS):
        sid = f"episodes={episodes},epsilon={eps},alpha={alpha},gamma={gamma}"
        base = _base("sarsa", episodes, eps, alpha, gamma)
        for seed in range(SEEDS):
            rows.append({"lake": "4x4", "environment": "original", "algorithm": "sarsa",
                         "setting": sid, "seed": seed,
                         "ratio_reaching": base + 0.01 * (seed - 1),
                         "found_correct": seed <= ALPHAS.index(alpha) - (eps == EPS[1])})
    for episodes, eps in itertools.product(EPISODES, EPS):
        base = _base("q_learning", episodes, eps, None, None)
        for seed in range(SEEDS):
            rows.append({"lake": "4x4", "environment": "original", "algorithm": "q_learning",
                         "setting": f"episodes={episodes},epsilon={eps}", "seed": seed,
                         "ratio_reaching": base + 0.02 * (seed - 1), "found_correct": seed == 0})
    return rows


@pytest.fixture(scope="module")
def results():
    frame = pd.DataFrame(_rows())
    frame["episodes_to_correct"] = np.where(frame["found_correct"], 50.0, np.nan)
    return frame


@pytest.fixture(scope="module")
def jobs(results):
    return sens.plan(results)


def _means(results: pd.DataFrame, algorithm: str) -> pd.Series:
    """Mean ratio of reaching per setting labels, by numpy over the seeds."""
    rows = results[results["algorithm"] == algorithm]
    out = {}
    for sid, group in rows.groupby("setting"):
        key = tuple(sorted(sens.parse_setting(sid).items()))
        out[key] = float(np.mean(group["ratio_reaching"].to_numpy()))
    return pd.Series(out)


def _lookup(means: pd.Series, **labels) -> float:
    return float(means[tuple(sorted(labels.items()))])


def test_plan_makes_a_sensitivity_figure_and_a_heatmap(jobs):
    assert [(j.file, j.kind) for j in jobs] == [("sensitivity_4x4_original.png", "sensitivity"),
                                               ("heatmap_4x4_original.png", "heatmap")]
    for job in jobs:
        assert job.kind in fig_mod.BUILDERS
        assert "4x4 lake, original environment" in job.title
    args = jobs[0].args
    assert args["x_label"] == sens.AXIS_NAMES["alpha"]
    assert args["ticks"] == list(ALPHAS)
    assert args["positions"] == [0.1, 0.5, 1.0]
    assert args["categorical"] is False
    assert args["columns"] == ["γ = 0.9", "γ = 0.99"]


def test_plan_points_are_the_seeds_means_with_episodes_held_at_the_best(results, jobs):
    means = _means(results, "sarsa")
    lines = [line for line in jobs[0].args["lines"] if line["algorithm"] == "sarsa"]
    assert len(lines) == len(EPS) * len(GAMMAS)
    for line in lines:
        eps = line["label"].split("ε ")[1]
        gamma = GAMMAS[line["column"]]
        # best episodes by numpy: the largest sum over α of the setting means
        sums = [sum(_lookup(means, episodes=e, epsilon=eps, alpha=a, gamma=gamma)
                    for a in ALPHAS) for e in EPISODES]
        best = EPISODES[int(np.argmax(sums))]
        by_hand = EPISODES[1] if (eps == EPS[0]) == (gamma == GAMMAS[0]) else EPISODES[0]
        assert best == by_hand
        assert line["held"] == {"episodes": best}
        assert f"SARSA, ε {eps}, γ = {gamma}: episodes={best}" in jobs[0].caption
        assert line["x"] == [0.1, 0.5, 1.0]
        assert line["style"] == EPS.index(eps)
        for alpha, reaching, correct in zip(ALPHAS, line["reaching"], line["correct"],
                                            strict=True):
            assert np.mean(reaching) == pytest.approx(
                _lookup(means, episodes=best, epsilon=eps, alpha=alpha, gamma=gamma))
            assert np.mean(reaching) == pytest.approx(_base("sarsa", best, eps, alpha, gamma))
            k = sum(seed <= ALPHAS.index(alpha) - (eps == EPS[1]) for seed in range(SEEDS))
            assert correct.tolist() == sorted([1.0] * k + [0.0] * (SEEDS - k), reverse=True)


def test_an_algorithm_without_the_x_axis_or_gamma_is_flat_in_every_column(results, jobs):
    means = _means(results, "q_learning")
    lines = [line for line in jobs[0].args["lines"] if line["algorithm"] == "q_learning"]
    assert [line["column"] for line in lines] == [-1, -1]  # no γ axis: every column
    for line, eps in zip(lines, EPS, strict=True):
        assert line["x"] is None and line["label"].endswith("(α fixed)")
        best = EPISODES[int(np.argmax([_lookup(means, episodes=e, epsilon=eps)
                                       for e in EPISODES]))]
        assert best == (EPISODES[1] if eps == EPS[1] else EPISODES[0])
        assert line["held"] == {"episodes": best}
        assert len(line["reaching"]) == 1
        assert np.mean(line["reaching"][0]) == pytest.approx(_lookup(means, episodes=best,
                                                                     epsilon=eps))


def test_heatmap_cells_by_numpy(results, jobs):
    panels = {p["algorithm"]: p for p in jobs[1].args["panels"]}
    assert list(panels) == ["sarsa", "q_learning"]
    sarsa = panels["sarsa"]
    means = _means(results, "sarsa")
    assert (sarsa["rows"], sarsa["cols"]) == (list(EPS), list(ALPHAS))
    # episodes and γ held jointly at the best sum over the 2 × 3 cells
    pairs = list(itertools.product(EPISODES, GAMMAS))
    sums = [sum(_lookup(means, episodes=e, epsilon=x, alpha=a, gamma=g)
                for x in EPS for a in ALPHAS) for e, g in pairs]
    e, g = pairs[int(np.argmax(sums))]
    assert sarsa["held"] == {"episodes": e, "gamma": g}
    assert f"held at episodes={e}, gamma={g}" in sarsa["title"]
    expected = np.array([[_lookup(means, episodes=e, epsilon=x, alpha=a, gamma=g)
                          for a in ALPHAS] for x in EPS])
    np.testing.assert_allclose(sarsa["mean"], expected)
    rows = results[results["algorithm"] == "sarsa"]
    for i, x in enumerate(EPS):
        for j, a in enumerate(ALPHAS):
            sid = f"episodes={e},epsilon={x},alpha={a},gamma={g}"
            found = rows.loc[rows["setting"] == sid, "found_correct"].to_numpy()
            assert sarsa["correct"][i, j] == found.sum()
            assert sarsa["seeds"][i, j] == SEEDS
    q = panels["q_learning"]  # no α: ε × episodes, nothing else to hold
    assert (q["rows"], q["cols"], q["held"]) == (list(EPS), list(EPISODES), {})
    qm = _means(results, "q_learning")
    np.testing.assert_allclose(q["mean"], [[_lookup(qm, episodes=ep, epsilon=x)
                                            for ep in EPISODES] for x in EPS])
    assert (q["correct"] == 1).all() and (q["seeds"] == SEEDS).all()


# ---------------------------------------------------------------------------- the held-at-best rule
def _line_results(scores: dict[tuple[str, str], tuple[float, float]]) -> pd.DataFrame:
    """One algorithm, α 0.1 and 0.2 on x, episodes × max_steps to hold: ``scores[(episodes,
    max_steps)]`` are the two points' ratios (every seed alike)."""
    rows = []
    for (episodes, max_steps), values in scores.items():
        for alpha, value in zip(("0.1", "0.2"), values, strict=True):
            for seed in range(2):
                rows.append({"lake": "4x4", "environment": "original", "algorithm": "sarsa",
                             "setting": f"episodes={episodes},max_steps={max_steps},"
                                        f"alpha={alpha}",
                             "seed": seed, "ratio_reaching": value, "found_correct": True})
    return pd.DataFrame(rows)


def test_held_axes_are_chosen_jointly_by_the_sum_over_x():
    # by axis alone 200 episodes would win (1.2 against 1.0); jointly (100, 50) does (1.0)
    scores = {("100", "50"): (0.3, 0.7), ("100", "none"): (0.0, 0.0),
              ("200", "50"): (0.3, 0.3), ("200", "none"): (0.3, 0.3)}
    (job, _heatmap) = sens.plan(_line_results(scores))
    (line,) = job.args["lines"]
    assert line["held"] == {"episodes": "100", "max_steps": "50"}
    assert [np.mean(v) for v in line["reaching"]] == [0.3, 0.7]
    assert "SARSA: episodes=100, max_steps=50" in job.caption


def test_held_axes_tie_goes_to_the_first_in_grid_order_and_nan_counts_as_zero():
    # sums 0.2, 0.25 (a NaN point counts 0), 0.25, 0.1: the second and third tie
    scores = {("100", "50"): (0.1, 0.1), ("200", "50"): (0.25, np.nan),
              ("100", "none"): (0.2, 0.05), ("200", "none"): (0.0, 0.1)}
    frame = _line_results(scores)
    (job, _heatmap) = sens.plan(frame)
    assert job.args["lines"][0]["held"] == {"episodes": "200", "max_steps": "50"}
    first = frame["setting"].str.startswith("episodes=100,max_steps=none")
    (job, _heatmap) = sens.plan(pd.concat([frame[first], frame[~first]]))
    assert job.args["lines"][0]["held"] == {"episodes": "100", "max_steps": "none"}


def test_x_axis_falls_back_when_alpha_does_not_vary():
    rows = []
    for episodes, eps, gamma in itertools.product(("100", "200"), EPS, ("0.9", "0.99")):
        for algorithm in ("mc", "sarsa"):
            rows.append({"lake": "4x4", "environment": "original", "algorithm": algorithm,
                         "setting": f"episodes={episodes},epsilon={eps},alpha=0.1,"
                                    f"gamma={gamma}",
                         "seed": 0, "ratio_reaching": 0.5, "found_correct": False})
    job = sens.plan(pd.DataFrame(rows))[0]
    assert job.args["x_label"] == "episodes" and job.args["ticks"] == ["100", "200"]
    assert len(job.args["columns"]) == 2 and len(job.args["lines"]) == 2 * 2 * 2
    only_eps = pd.DataFrame([{"lake": "4x4", "environment": "original", "algorithm": "mc",
                              "setting": f"epsilon={eps}", "seed": 0, "ratio_reaching": 0.5,
                              "found_correct": True} for eps in EPS])
    jobs = sens.plan(only_eps)
    assert [j.kind for j in jobs] == ["sensitivity"]  # one axis: no heatmap
    assert jobs[0].args["ticks"] == list(EPS) and jobs[0].args["categorical"]
    assert [line["label"] for line in jobs[0].args["lines"]] == ["Monte Carlo"]


# ---------------------------------------------------------------------------- no grid
def test_no_job_without_a_grid(results):
    default = results.assign(setting="default")
    assert sens.plan(default) == []
    assert sens.plan(results.drop(columns="setting")) == []
    # one setting per (lake, algorithm), even if the settings differ between algorithms
    one_each = results[results["setting"].isin(["episodes=100,epsilon=constant:0.1,alpha=0.1,"
                                                "gamma=0.9", "episodes=100,epsilon="
                                                "constant:0.1"])]
    assert one_each["algorithm"].nunique() == 2
    assert sens.plan(one_each) == []
    assert sens.plan(results.iloc[:0]) == []


def test_plan_refuses_what_is_not_results(results):
    with pytest.raises(ValueError, match="^results: expected a pandas DataFrame"):
        sens.plan(results.to_dict("records"))
    with pytest.raises(ValueError, match="^results: missing column.*found_correct"):
        sens.plan(results.drop(columns="found_correct"))
    with pytest.raises(ValueError, match="^setting: "):
        sens.plan(results.assign(setting="alpha"))


def test_plan_on_a_real_grid_study(study):
    """Ids from a parsed study, with made-up metrics: a figure per (lake, environment)."""
    rows = [{"lake": c["lake"], "environment": c["environment"], "algorithm": c["algorithm"],
             "setting": c["setting"], "seed": seed, "ratio_reaching": 0.5 + 0.1 * seed,
             "found_correct": bool(seed)} for c in study.cells for seed in study.seeds]
    jobs = sens.plan(pd.DataFrame(rows))
    assert [j.file for j in jobs] == [
        "sensitivity_4x4_original.png", "heatmap_4x4_original.png",
        "sensitivity_4x4_slippery-slip-0.1.png", "heatmap_4x4_slippery-slip-0.1.png"]
    args = jobs[0].args
    # α: sarsa's numbers and strings, mc's schedules: categorical, the number first
    assert args["categorical"] and args["ticks"][0] == "0.1"
    assert set(args["ticks"]) == {"0.1", "linear:0.5:0.05:3000", "visit_count",
                                  "linear:0.5:0.05:100%", "visit_count:0.8"}
    assert args["columns"] == ["γ = 0.9", "γ = 1"]
    assert len(jobs[1].args["panels"]) == 3


# ---------------------------------------------------------------------------- drawing
def _png(kind: str, args: dict) -> Image.Image:
    (data,) = fig_mod.render_job(kind, args)
    assert data.startswith(PNG)
    return Image.open(io.BytesIO(data))


def test_figures_are_pngs_for_one_and_several_columns_and_categorical_alpha(jobs, study):
    several = _png("sensitivity", jobs[0].args)
    one_column = {**jobs[0].args, "columns": [""],
                  "lines": [{**line, "column": 0 if line["column"] >= 0 else -1}
                            for line in jobs[0].args["lines"] if line["column"] in (0, -1)]}
    one = _png("sensitivity", one_column)
    assert several.width > one.width
    rows = [{"lake": "4x4", "environment": "original", "algorithm": "mc", "setting":
             f"alpha={a}", "seed": seed, "ratio_reaching": 0.4, "found_correct": True}
            for a in ("visit_count", "linear:0.5:0.05:100%", "0.1") for seed in range(2)]
    (categorical,) = sens.plan(pd.DataFrame(rows))
    assert categorical.args["ticks"] == ["0.1", "visit_count", "linear:0.5:0.05:100%"]
    assert categorical.args["positions"] == [0.0, 1.0, 2.0]
    _png("sensitivity", categorical.args)
    _png("heatmap", jobs[1].args)


def test_bands_are_the_bootstrap_intervals_of_each_point(jobs):
    args = jobs[0].args
    fig = fig_mod.sensitivity_figure(**args)
    ax = fig.axes[0]  # top left: ratio of reaching, γ 0.9
    (bands,) = ax.collections
    drawn = [line for line in args["lines"] if line["column"] == 0 and line["x"] is not None]
    for line, path in zip(drawn, bands.get_paths(), strict=False):
        stats = np.array([bootstrap_ci(v) for v in line["reaching"]])
        n = len(line["x"])
        y = path.vertices[:2 * n, 1]
        np.testing.assert_allclose(y[:n], stats[:, 1])
        np.testing.assert_allclose(y[n:][::-1], stats[:, 2])
    # the lines' points are the means
    first = ax.lines[0]
    np.testing.assert_allclose(first.get_ydata(),
                               [np.mean(v) for v in args["lines"][0]["reaching"]])


def test_draw_functions_refuse_bad_arguments(jobs):
    with pytest.raises(ValueError, match="^lines: "):
        fig_mod.sensitivity_figure(**{**jobs[0].args, "lines": []})
    with pytest.raises(ValueError, match="^lines: column 5"):
        fig_mod.sensitivity_figure(**{**jobs[0].args, "lines": [
            {**jobs[0].args["lines"][0], "column": 5}]})
    panel = jobs[1].args["panels"][0]
    with pytest.raises(ValueError, match="^panels: mean of"):
        fig_mod.heatmap_figure("t", [{**panel, "mean": panel["mean"][:1]}])
    with pytest.raises(ValueError, match="^panels: "):
        fig_mod.heatmap_figure("t", [])
