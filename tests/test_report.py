"""The report: Tables 1-6 against numbers recomputed here, the report's reference numbers, the
claims on constructed data whose answer is known, every figure and GIF, report.md and
report.html, and `frozenlab report DIR` on a study written by `frozenlab run`."""

from __future__ import annotations

import heapq
import io
import json
import math
import re
from importlib import resources
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from PIL import Image

import frozenlab
from frozenlab import metrics
from frozenlab.cli import main
from frozenlab.metrics import bootstrap_ci
from frozenlab.report import MemorySource, build_report, make_report
from frozenlab.report import figures as fig_mod
from frozenlab.report.claim_checks import (
    NO_DATA,
    NOT_SUPPORTED,
    PARTLY,
    SUPPORTED,
    Evidence,
    claim_1,
    claim_2,
    claim_3,
    claim_4,
    claim_5,
    hole_adjacency,
)
from frozenlab.report.claims import check_claims
from frozenlab.report.reference import (
    ALGORITHMS,
    ENVIRONMENTS,
    LAKES,
    load_reference,
    reference_cell,
    table_number,
)
from frozenlab.report.table_data import build_tables, table_keys
from helpers import one_line_error

VARIANTS = {"original": {"rewards": "original", "actions": "all"},
            "reshaped": {"rewards": "reshaped", "actions": "all"},
            "valid": {"rewards": "original", "actions": "valid"}}
EPISODES = {"4x4": 300, "10x10": 800}
SEEDS = (0, 1)


def fill_source(lakes=LAKES, seeds=SEEDS) -> MemorySource:
    """The fake results source: tiny real training runs."""
    source = MemorySource()
    for algorithm in ALGORITHMS:
        for lake in lakes:
            for env, kwargs in VARIANTS.items():
                for seed in seeds:
                    result = frozenlab.train(algorithm, lake, episodes=EPISODES[lake], seed=seed,
                                             **kwargs)
                    source.add(result, lake=lake, environment=env)
    return source


@pytest.fixture(scope="module")
def source():
    return fill_source()


@pytest.fixture(scope="module")
def built(source, tmp_path_factory):
    out = tmp_path_factory.mktemp("study") / "report"
    return make_report(out.parent, out, source=source, dpi=60)


@pytest.fixture(scope="module")
def results(source):
    return source.load_results()


# ---------------------------------------------------------------------------- reference
def test_reference_numbers_are_exactly_the_json():
    shipped = json.loads(resources.files("frozenlab").joinpath("data/report_tables.json")
                         .read_text("utf-8"))
    assert load_reference() == shipped
    names = {"ratio_reaching": 0, "ratio_falling": 1, "episodes_to_plateau": 2,
             "final_path_length": 3}
    for algorithm in ALGORITHMS:
        for lake in LAKES:
            for env in ENVIRONMENTS:
                raw = shipped["tables"][algorithm][lake][env]
                cell = reference_cell(algorithm, lake, env)
                for key, i in names.items():
                    if raw[i] is None:
                        assert math.isnan(cell[key])
                    else:
                        assert cell[key] == raw[i]
    # a few read off the report's text by hand
    assert reference_cell("mc", "10x10", "reshaped")["ratio_reaching"] == 0.83518
    assert reference_cell("q_learning", "4x4", "valid")["episodes_to_plateau"] == 900
    assert math.isnan(reference_cell("mc", "10x10", "original")["episodes_to_plateau"])
    assert [table_number(a, lk) for a in ALGORITHMS for lk in LAKES] == [1, 2, 3, 4, 5, 6]


def test_shipped_json_is_whole_and_names_the_report():
    """The package's own copy of the report's numbers: every cell of Tables 1-6, each row's two
    ratios summing to 1 (to the report's rounding), paths no shorter than the lake's shortest,
    five claims, and a source that names the report itself (no file of a working tree)."""
    ref = load_reference()
    assert ref["columns"] == ["ratio_reaching", "ratio_falling", "episode_number",
                              "episode_length"]
    assert set(ref["notes"]) == set(ref["columns"])
    assert "ME5406" in ref["source"] and "Froze Lake Problem and Variations" in ref["source"]
    assert "/" not in ref["source"] and ".txt" not in ref["source"]
    shortest = {lake: frozenlab.LakeMap.builtin(lake).shortest_path_length() for lake in LAKES}
    assert set(ref["tables"]) == set(ALGORITHMS)
    for algorithm in ALGORITHMS:
        assert set(ref["tables"][algorithm]) == set(LAKES)
        for lake in LAKES:
            assert set(ref["tables"][algorithm][lake]) == set(ENVIRONMENTS)
            for env in ENVIRONMENTS:
                reach, fall, number, length = ref["tables"][algorithm][lake][env]
                assert 0.0 <= reach <= 1.0 and 0.0 <= fall <= 1.0
                assert reach + fall == pytest.approx(1.0, abs=0.002), (algorithm, lake, env)
                assert (number is None) == (length is None)
                if number is not None:
                    assert isinstance(number, int) and number > 0
                    assert length >= shortest[lake]
    assert len(ref["claims"]) == 5 and all(isinstance(c, str) and c for c in ref["claims"])


# ---------------------------------------------------------------------------- tables
def test_tables_are_the_means_recomputed_with_numpy(built, results):
    tables = built.tables
    assert sorted(tables["table"].unique()) == [1, 2, 3, 4, 5, 6]
    for (algorithm, lake, env), rows in results.groupby(["algorithm", "lake", "environment"]):
        cell = tables[(tables["algorithm"] == algorithm) & (tables["lake"] == lake)
                      & (tables["environment"] == env)].set_index("metric")
        reach = rows["ratio_reaching"].to_numpy(dtype=float)
        assert cell.loc["ratio_reaching", "mean"] == pytest.approx(np.mean(reach), abs=1e-12)
        assert (cell.loc["ratio_reaching", "low"], cell.loc["ratio_reaching", "high"]) == \
            pytest.approx(bootstrap_ci(reach)[1:])
        fall = rows["ratio_falling"].to_numpy(dtype=float)
        assert cell.loc["ratio_falling", "mean"] == pytest.approx(fall.mean(), abs=1e-12)
        found = rows["found_correct"].to_numpy(dtype=bool)
        assert cell.loc["found_correct", "mean"] == pytest.approx(found.mean())
        # episode number and length: the mean over the seeds that found a correct policy
        assert cell.loc["episodes_to_correct", "n"] == found.sum()
        assert cell.loc["episodes_to_correct", "of"] == len(rows)
        if found.any():
            k = rows.loc[found, "episodes_to_correct"].to_numpy(dtype=float)
            assert cell.loc["episodes_to_correct", "mean"] == pytest.approx(k.mean())
            length = rows.loc[found, "final_path_length"].to_numpy(dtype=float)
            assert cell.loc["final_path_length", "mean"] == pytest.approx(length.mean())
        else:
            assert math.isnan(cell.loc["episodes_to_correct", "mean"])
        # the report's numbers, each on the one row it is compared with: its falling on
        # falling + cut where a run of the table was cut, its episode number on the plateau
        # reading (not gated: every seed that had one)
        ref = reference_cell(algorithm, lake, env)
        table = results[(results["algorithm"] == algorithm) & (results["lake"] == lake)]
        cut = bool((table["ratio_cut"] > 0).any())
        falling = "ratio_falling_cut" if cut else "ratio_falling"
        for metric, key in (("ratio_reaching", "ratio_reaching"), (falling, "ratio_falling"),
                            ("episodes_to_plateau", "episodes_to_plateau"),
                            ("final_path_length", "final_path_length")):
            a, b = cell.loc[metric, "report"], ref[key]
            assert (math.isnan(a) and math.isnan(b)) or a == b
        other = "ratio_falling" if cut else "ratio_falling_cut"
        assert math.isnan(cell.loc[other, "report"]) and cell.loc[other, "report_trivial"] is None
        both = (rows["ratio_falling"] + rows["ratio_cut"]).to_numpy(dtype=float)
        assert cell.loc["ratio_falling_cut", "mean"] == pytest.approx(both.mean(), abs=1e-12)
        onset = rows["episodes_to_plateau"].to_numpy(dtype=float)
        assert cell.loc["episodes_to_plateau", "n"] == np.isfinite(onset).sum()
        if np.isfinite(onset).any():
            assert cell.loc["episodes_to_plateau", "mean"] == pytest.approx(np.nanmean(onset))


def test_one_cell_by_hand(results):
    rows = results[(results["algorithm"] == "q_learning") & (results["lake"] == "10x10")
                   & (results["environment"] == "reshaped")]
    tables = build_tables(results)
    row = tables[(tables["table"] == 6) & (tables["environment"] == "reshaped")
                 & (tables["metric"] == "ratio_reaching")].iloc[0]
    assert row["mean"] == pytest.approx(float(np.mean(rows["ratio_reaching"])))
    assert row["report"] == 0.6963


def test_tables_csv_and_markdown(built):
    csv = pd.read_csv(built.tables_csv)
    assert list(csv.columns) == ["table", "algorithm", "lake", "environment", "metric", "label",
                                 "mean", "low", "high", "n", "of", "has_data", "report",
                                 "report_never", "report_trivial", "report_comparable",
                                 "report_within_ci", "report_within_runs", "value_counts",
                                 "setting", "settings", "shown"]
    assert csv["shown"].all()  # one setting per (lake, algorithm): the tables show them all
    merged = csv.merge(built.tables, on=["table", "environment", "metric"], suffixes=("", "_b"))
    assert len(merged) == len(built.tables)
    np.testing.assert_allclose(merged["mean"], merged["mean_b"], rtol=1e-9)
    text = built.tables_md.read_text()
    for n in range(1, 7):
        assert f"### Table {n}: " in text
    for label in ("reshape reward", "valid action", "ratio of reaching (ours)", "(report)",
                  "ratio of cut episodes", "first success",
                  "final success probability", "seeds with a correct policy",
                  "episodes to the plateau (W=100, q′=0.9) (ours)",
                  "first correct greedy policy", "correct to the end"):
        assert label in text
    # left out of the printed tables (they fit a window), kept in tables.csv
    assert "episodes to optimal policy" not in text
    assert "episodes_to_optimal" in set(csv["metric"])
    assert re.search(r"\(\d+/2 seeds\)", text)
    assert "| 85.6% |" in text and "| 83.518% |" in text  # the report's numbers, as printed


def test_extra_algorithm_gets_its_own_table():
    frame = pd.DataFrame([
        {"run_id": f"r{i}", "algorithm": alg, "lake": "4x4", "environment": "original",
         "seed": i, "ratio_reaching": 0.5, "episodes": 10}
        for i, alg in enumerate(["sarsa", "double_q"])])
    assert table_keys(frame) == [(3, "sarsa", "4x4"), (7, "double_q", "4x4")]


# ---------------------------------------------------------------------------- claims
def fake_frame(ratios: dict, seeds: int = 6, found=None, episodes_to_correct=None):
    """Results rows with ratio of reaching ``ratios[(algorithm, lake, env)]`` (± 0.005 noise)."""
    rng = np.random.default_rng(1)
    rows = []
    for (algorithm, lake, env), ratio in ratios.items():
        for seed in range(seeds):
            ok = True if found is None else found.get((algorithm, lake, env), True)
            k = None if not ok else (episodes_to_correct or {}).get((algorithm, lake, env), 100)
            rows.append({"run_id": f"{algorithm}-{lake}-{env}-{seed}", "algorithm": algorithm,
                         "lake": lake, "environment": env, "seed": seed, "episodes": 1000,
                         "ratio_reaching": ratio + rng.uniform(-0.005, 0.005),
                         "found_correct": ok, "episodes_to_correct": k})
    return pd.DataFrame(rows)


def grid(values_4x4: dict, values_10x10: dict, envs=("original",)):
    return {(a, lake, e): v for lake, values in (("4x4", values_4x4), ("10x10", values_10x10))
            for a, v in values.items() for e in envs}


def test_claim_3_known_answers():
    text = "claim 3"
    good = fake_frame(grid({"mc": 0.5, "sarsa": 0.9, "q_learning": 0.9},
                           {"mc": 0.1, "sarsa": 0.8, "q_learning": 0.6}))
    claim = claim_3(Evidence(good), text)
    assert claim.verdict == SUPPORTED
    assert claim.numbers["4x4"]["mc"]["mean"] == pytest.approx(
        good.query("algorithm == 'mc' and lake == '4x4'")["ratio_reaching"].mean())
    flipped = fake_frame(grid({"mc": 0.95, "sarsa": 0.5, "q_learning": 0.9},
                              {"mc": 0.9, "sarsa": 0.3, "q_learning": 0.6}))
    assert claim_3(Evidence(flipped), text).verdict == NOT_SUPPORTED
    # MC worst, similar on 4x4, but Q-learning beats SARSA on 10x10: two of three parts
    mixed = fake_frame(grid({"mc": 0.5, "sarsa": 0.9, "q_learning": 0.9},
                            {"mc": 0.1, "sarsa": 0.5, "q_learning": 0.7}))
    claim = claim_3(Evidence(mixed), text)
    assert claim.verdict == PARTLY
    assert [h for _, h in claim.parts] == [True, True, False]
    missing = good[good["algorithm"] != "mc"]
    assert claim_3(Evidence(missing), text).verdict == NO_DATA


def test_claim_5_known_answers():
    ratios = {("mc", "10x10", e): 0.5 for e in ("original", "reshaped", "valid")}
    as_report = fake_frame(ratios, found={("mc", "10x10", "original"): False})
    assert claim_5(Evidence(as_report), "c5").verdict == SUPPORTED
    opposite = fake_frame(ratios, found={("mc", "10x10", "reshaped"): False,
                                         ("mc", "10x10", "valid"): False})
    assert claim_5(Evidence(opposite), "c5").verdict == NOT_SUPPORTED
    everywhere = fake_frame(ratios)
    assert claim_5(Evidence(everywhere), "c5").verdict == PARTLY


def test_claim_4_known_answers():
    envs = ("original", "reshaped", "valid")
    base = {(a, lake, e): 0.5 for a in ALGORITHMS for lake in LAKES for e in envs}
    better = {k: (0.5 if k[2] == "original" else 0.8) for k in base}
    faster = {k: (500 if k[2] == "original" else 200) for k in base}
    # 12 seeds: a paired comparison's sign-flip p-value can reach 2/4096, 24 times that < 0.05
    claim = claim_4(Evidence(fake_frame(better, 12, episodes_to_correct=faster)), "c4")
    assert claim.verdict == SUPPORTED
    assert claim.numbers["improved"] == claim.numbers["comparisons"] == 24
    worse = {k: (0.8 if k[2] == "original" else 0.5) for k in base}
    slower = {k: (200 if k[2] == "original" else 500) for k in base}
    claim = claim_4(Evidence(fake_frame(worse, 12, episodes_to_correct=slower)), "c4")
    assert claim.verdict == NOT_SUPPORTED
    assert claim.numbers["improved"] == 0 and claim.numbers["worse"] == 24
    # never finding a policy counts as the whole training (1000 episodes): slower than 500
    never = fake_frame(better, 12, episodes_to_correct=faster,
                       found={k: k[2] == "original" for k in base})
    assert claim_4(Evidence(never), "c4").numbers["improved"] == 12
    # 6 seeds: 24 x 2/64 >= 0.05, no comparison can be significant: no data, said so
    claim = claim_4(Evidence(fake_frame(better, episodes_to_correct=faster)), "c4")
    assert claim.verdict == NO_DATA and claim.numbers["smallest_p"] == 2 / 64
    assert claim.details[-1].startswith("too few paired seeds to test: with 6 the smallest")


def _paths_frame(lake, algorithms, env="original", seeds=3):
    return pd.DataFrame([{"run_id": f"{a}-{seed}", "algorithm": a, "lake": lake,
                          "environment": env, "seed": seed, "ratio_reaching": 0.5,
                          "episodes": 10}
                         for a in algorithms for seed in range(seeds)])


def test_claim_1_known_answers():
    lake = frozenlab.LakeMap.builtin("4x4")
    frame = _paths_frame("4x4", ALGORITHMS)
    right = [0, 1, 2, 6, 10, 14, 15]
    down = [0, 4, 8, 9, 13, 14, 15]
    same = {rid: right for rid in frame["run_id"]}
    claim = claim_1(Evidence(frame, same, {"4x4": lake}), "c1")
    assert claim.verdict == SUPPORTED
    assert claim.numbers["sarsa"]["share_6_step_path"] == 1.0
    differ = {rid: (down if rid.startswith("mc") else right) for rid in frame["run_id"]}
    # every run on a 6-step path but Monte Carlo on another one: only the first part holds,
    # which any converged policy gives (the shortest path), so not "partly"
    differed = claim_1(Evidence(frame, differ, {"4x4": lake}), "c1")
    assert [h for _, h in differed.parts] == [True, False, False]
    assert differed.verdict == NOT_SUPPORTED
    holes = {rid: [0, 4, 5] for rid in frame["run_id"]}  # every run falls into the hole at 5
    assert claim_1(Evidence(frame, holes, {"4x4": lake}), "c1").verdict == NOT_SUPPORTED
    assert claim_1(Evidence(frame), "c1").verdict == NO_DATA


def _safest_path(lake) -> list[int]:
    """Dijkstra: the path to the goal through the fewest cells next to a hole."""
    grid, (nrows, ncols) = lake.grid, lake.shape
    start, goal = lake.state(*lake.start), lake.state(*lake.goal)

    def near(s):
        return hole_adjacency(lake, [s]) if grid[divmod(s, ncols)] not in "HG" else 0.0

    dist, prev, queue = {start: 0.0}, {}, [(0.0, start)]
    while queue:
        d, s = heapq.heappop(queue)
        if s == goal:
            break
        r, c = divmod(s, ncols)
        for dr, dc in ((0, 1), (1, 0), (0, -1), (-1, 0)):
            rr, cc = r + dr, c + dc
            if 0 <= rr < nrows and 0 <= cc < ncols and grid[rr, cc] != "H":
                s2 = rr * ncols + cc
                d2 = d + 1.0 + 100.0 * near(s2)
                if d2 < dist.get(s2, math.inf):
                    dist[s2], prev[s2] = d2, s
                    heapq.heappush(queue, (d2, s2))
    path = [goal]
    while path[-1] != start:
        path.append(prev[path[-1]])
    return path[::-1]


def test_claim_2_known_answers():
    lake = frozenlab.LakeMap.builtin("10x10")
    model = frozenlab.TabularModel.from_lake(lake)
    optimal = fig_mod.policy_path(model, frozenlab.value_iteration(model, 0.95).policy)
    safe = _safest_path(lake)
    assert hole_adjacency(lake, safe) < hole_adjacency(lake, optimal)
    frame = _paths_frame("10x10", ("sarsa", "q_learning"))
    as_report = {rid: (optimal if rid.startswith("q_") else safe) for rid in frame["run_id"]}
    claim = claim_2(Evidence(frame, as_report, {"10x10": lake}), "c2")
    assert claim.verdict == SUPPORTED
    assert claim.numbers["q_learning_share_optimal"] == 1.0
    swapped = {rid: (safe if rid.startswith("q_") else optimal) for rid in frame["run_id"]}
    if len(safe) - 1 > lake.shortest_path_length():  # the safe path is longer than optimal
        assert claim_2(Evidence(frame, swapped, {"10x10": lake}), "c2").verdict == NOT_SUPPORTED
    stuck = {rid: [0, 0] for rid in frame["run_id"]}
    assert claim_2(Evidence(frame, stuck, {"10x10": lake}), "c2").verdict == NOT_SUPPORTED


def test_claims_of_the_built_report(built):
    texts = load_reference()["claims"]
    assert [c.text for c in built.claims] == texts
    # the built study has 2 seeds: too few for claim 4's paired tests to reach 5% after
    # Holm's correction (the smallest sign-flip p-value is 2/4), which it says
    four = built.claims[3]
    assert four.verdict == NO_DATA and four.details[-1].startswith("too few paired seeds")
    assert all(c.verdict in (SUPPORTED, NOT_SUPPORTED, PARTLY) for c in built.claims
               if c is not four)
    stored = json.loads(built.claims_json.read_text())
    assert [c["verdict"] for c in stored] == [c.verdict for c in built.claims]
    assert all(c["numbers"] for c in stored)


def test_check_claims_says_no_data_without_runs():
    frame = _paths_frame("4x4", ("sarsa",))
    assert {c.verdict for c in check_claims(Evidence(frame))} == {NO_DATA}


# ---------------------------------------------------------------------------- files
def test_every_png_and_gif_opens(built):
    figures = sorted((built.out / "figures").glob("*.png"))
    assert figures == sorted(built.figures)
    # Figure 11 per algorithm × lake × environment; paths, curves, values per lake ×
    # environment; one distribution per lake; the headline's rank histogram
    assert len(figures) == 18 + 6 + 6 + 6 + 2 + 1
    for path in figures:
        with Image.open(path) as img:
            img.verify()
        with Image.open(path) as img:
            img.load()
            assert img.format == "PNG" and img.width > 100 and img.height > 100
    gifs = sorted((built.out / "gifs").glob("*.gif"))
    assert len(gifs) == 18
    frames = []
    for path in gifs:
        with Image.open(path) as img:
            assert img.format == "GIF"
            frames.append(img.n_frames)  # a policy stuck at the start is one still frame
    assert max(frames) > 6
    leftovers = [p for p in built.out.rglob("*") if p.name.endswith(".tmp")]
    assert leftovers == []


def test_report_md_links_resolve(built):
    text = built.markdown.read_text()
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
    assert len(links) == len(built.figures) + len(built.gifs)
    for link in links:
        assert (built.out / link).is_file(), link
    assert "## Metrics" in text and "episodes to a correct policy" in text
    for claim in built.claims:  # a claim this study has no cells for is left out
        assert (f"### Claim {claim.number}: {claim.verdict}" in text) == (
            claim.verdict != NO_DATA)


def test_report_html_is_self_contained(built):
    text = built.html.read_text()
    sources = re.findall(r'<img src="([^"]+)"', text)
    assert len(sources) == len(built.figures) + len(built.gifs)
    assert all(s.startswith(("data:image/png;base64,", "data:image/gif;base64,"))
               for s in sources)
    assert not re.search(r'(src|href)="(?!data:|#)', text)  # nothing outside the page
    assert "imagesOk" in text
    # the claims with data are in the page, those this study cannot check are left out
    assert any(c.verdict == "no data" for c in built.claims)
    for claim in built.claims:
        shown = claim.text.replace("'", "&#x27;") in text
        assert shown == (claim.verdict != "no data"), claim.number
    unchecked = [c for c in built.claims if c.verdict == "no data"]
    assert ", ".join(str(c.number) for c in unchecked) + " cannot be checked on this study" \
        in text
    for claim in unchecked:  # with the claim's own reason (review of issue 19)
        assert f"claim {claim.number} needs: {claim.parts[0][0]}" in text.replace("&#x27;", "'")
    assert build_report.__doc__


#: Every figure of the report, by file name pattern, for a study of 3 algorithms × 2 lakes ×
#: 3 environments (the built-in study's shape).
FIGURE_NAMES = sorted(
    [f"fig11_{a}_{lake}_{e}.png" for a in ALGORITHMS for lake in LAKES for e in ENVIRONMENTS]
    + [f"{kind}_{lake}_{e}.png" for kind in ("paths", "curves", "values") for lake in LAKES
       for e in ENVIRONMENTS]
    + [f"episodes_to_correct_{lake}.png" for lake in LAKES] + ["pit_histogram.png"])
GIF_NAMES = sorted(f"{a}_{lake}_{e}.gif" for a in ALGORITHMS for lake in LAKES
                   for e in ENVIRONMENTS)


def _embedded(html: str) -> list[tuple[str, str, bytes]]:
    """(mime, alt text, decoded bytes) of every image the page embeds, in order."""
    import base64

    found = re.findall(r'<img src="data:(image/[a-z]+);base64,([A-Za-z0-9+/=]+)" alt="([^"]*)"',
                       html)
    return [(mime, alt, base64.b64decode(data)) for mime, data, alt in found]


def test_the_report_has_every_figure_and_the_page_embeds_the_files(built):
    """The figures and GIFs the report has always had, each linked from report.md, written to
    its file, decoding as what it claims to be, and embedded in report.html byte for byte."""
    from html import unescape

    assert sorted(p.name for p in built.figures) == FIGURE_NAMES
    assert sorted(p.name for p in built.gifs) == GIF_NAMES
    links = re.findall(r"!\[([^\]]*)\]\(([^)]+)\)", built.markdown.read_text())
    by_title = {("image/gif" if link.endswith(".gif") else "image/png", title): link
                for title, link in links}
    assert len(by_title) == len(links) == len(FIGURE_NAMES) + len(GIF_NAMES)
    assert sorted(link.rsplit("/", 1)[1] for link in by_title.values()) == \
        sorted(FIGURE_NAMES + GIF_NAMES)
    images = _embedded(built.html.read_text())
    assert len(images) == len(links)
    for mime, alt, data in images:
        link = by_title.pop((mime, unescape(alt)))
        path = built.out / link
        assert path.read_bytes() == data, link
        with Image.open(path) as img:
            assert img.format == ("GIF" if mime == "image/gif" else "PNG")
            img.load()
            assert img.width > 50 and img.height > 50
    assert by_title == {}


def test_workers_draw_the_same_bytes_as_this_process(source, built, tmp_path, monkeypatch):
    """Drawn here (workers=1) or on worker processes, with the Figure 11s shared out among
    jobs one way or another, every file of the report is the same."""
    from frozenlab.report import plan

    here = make_report(built.out.parent, tmp_path / "here", source=source, dpi=60, workers=1)
    monkeypatch.setattr(plan, "FIG11_PER_JOB", 2)
    pool = make_report(built.out.parent, tmp_path / "pool", source=source, dpi=60, workers=2)
    names = sorted(str(p.relative_to(here.out)) for p in here.out.rglob("*") if p.is_file())
    assert names == sorted(str(p.relative_to(pool.out)) for p in pool.out.rglob("*")
                           if p.is_file())
    assert len(names) == len(FIGURE_NAMES) + len(GIF_NAMES) + 6
    for name in names:
        assert (here.out / name).read_bytes() == (pool.out / name).read_bytes(), name
    for name in FIGURE_NAMES:  # and the module fixture (default workers) drew them alike
        assert (built.out / "figures" / name).read_bytes() == \
            (here.out / "figures" / name).read_bytes(), name


def test_figure11_drawn_in_turn_on_one_figure_equals_a_new_figure(source):
    """A job draws several Figure 11s on one figure; each must be the picture a new figure
    gives (a run that never reaches the goal included, whose panel says "never")."""
    rows = source.load_results().sort_values(["lake", "algorithm", "environment", "seed"])
    traces = [source.load_trace(None, rid) for rid in rows["run_id"][::2]]
    never = pd.DataFrame({"episode": np.arange(1, 51), "outcome": np.full(50, 2, np.int8),
                          "length": np.full(50, 3, np.int32), "return": np.full(50, -1.0)})
    traces = traces[:3] + [never] + traces[3:6] + [never, traces[0]]
    drawn = fig_mod.render_job("figure11", {"runs": [
        {"trace": {k: t[k].to_numpy() for k in ("episode", "outcome", "length", "return")},
         "title": f"run {i}"} for i, t in enumerate(traces)]}, dpi=50)
    assert len(drawn) == len(traces)
    for i, (trace, data) in enumerate(zip(traces, drawn, strict=True)):
        assert data == fig_mod.figure_png(fig_mod.figure11(trace, f"run {i}"), dpi=50), i
    fig = fig_mod.figure11(never, "never")
    assert [t.get_text() for t in fig.axes[2].texts] == ["never"]
    assert fig.axes[2].get_title() == "steps of each successful episode"


def test_gif_frames_are_the_lake_frames(source):
    """The GIFs hold exactly render.lake_frame's pictures (one exact palette, no
    quantisation), one frame per state, the last one held longest."""
    from frozenlab import render

    lake = frozenlab.LakeMap.builtin("10x10")
    states = [0, 1, 11, 12, 13, 23, 33, 43, 44, 45, 45]
    for cell in (8, 32):
        data = fig_mod.path_gif(lake, states, cell=cell)
        with Image.open(io.BytesIO(data)) as img:
            frames, durations = [], []
            for k in range(img.n_frames):
                img.seek(k)
                frames.append(np.asarray(img.convert("RGB")))
                durations.append(img.info["duration"])
        # a repeated last state is one longer frame in the GIF
        expected = [render.lake_frame(lake, robot=s, cell=cell) for s in states[:-1]]
        assert len(frames) == len(expected)
        for got, want in zip(frames, expected, strict=True):
            np.testing.assert_array_equal(got, want)
        assert durations[-1] > durations[0]
    indexed = render.robot_frames_indexed(lake, states[:3], cell=16)
    assert indexed is not None
    palette, pictures = indexed
    for s, picture in zip(states[:3], pictures, strict=True):
        np.testing.assert_array_equal(palette[picture], render.lake_frame(lake, robot=s, cell=16))


def test_band_skips_only_points_where_every_seed_agrees():
    rng = np.random.default_rng(3)
    values = (rng.random((7, 300)) < 0.4).astype(float)
    values[:, :120] = 0.0  # nothing learned yet
    values[:, 250:] = 1.0  # every seed has it
    np.testing.assert_array_equal(np.stack(fig_mod.band(values, seed=2)),
                                  np.stack(metrics.bootstrap_band(values, seed=2)))
    ratio = fig_mod.moving_ratio(values, 10)
    np.testing.assert_array_equal(np.stack(fig_mod.band(ratio, seed=0)),
                                  np.stack(metrics.bootstrap_band(ratio, seed=0)))
    keep = np.array([0, 5, 9, 10, 11, 150, 299])
    np.testing.assert_array_equal(fig_mod.moving_ratio(values, 10, at=keep),
                                  fig_mod.moving_ratio(values, 10)[:, keep])


def test_build_report_returns_the_html(source, tmp_path):
    small = MemorySource()
    for algorithm in ALGORITHMS:
        small.add(frozenlab.train(algorithm, "4x4", episodes=60, seed=0), lake="4x4",
                  environment="original")
    path = build_report(tmp_path, source=small)
    assert path == tmp_path / "report" / "report.html" and path.is_file()


def test_representative_seed_is_the_median():
    from frozenlab.report.runs import representative

    rows = pd.DataFrame({"seed": [0, 1, 2, 3, 4], "ratio_reaching": [0.9, 0.1, 0.5, 0.7, 0.3]})
    assert int(representative(rows)["seed"]) == 2


def test_moving_ratio_and_band():
    hits = np.array([[1, 0, 1, 1, 0, 0]], dtype=bool)
    np.testing.assert_allclose(fig_mod.moving_ratio(hits, 2)[0], [1, 0.5, 0.5, 1, 0.5, 0])
    curves = np.array([[0.0, 1.0], [1.0, 1.0]])
    mean, lo, hi = metrics.bootstrap_band(curves)
    np.testing.assert_allclose(mean, [0.5, 1.0])
    assert lo[0] <= 0.5 <= hi[0] and lo[1] == hi[1] == 1.0


# ---------------------------------------------------------------------------- the command
STUDY = """
name = "tiny-report"
target = "report"
seeds = 2
algorithms = ["mc", "sarsa", "q_learning"]
[[lakes]]
map = "4x4"
episodes = 150
[environments]
original = { rewards = "original", actions = "all" }
reshaped = { rewards = "reshaped", actions = "all" }
valid    = { rewards = "original", actions = "valid" }
"""


@pytest.fixture(scope="module")
def study_dir(tmp_path_factory):
    base = tmp_path_factory.mktemp("run")
    study = base / "tiny.toml"
    study.write_text(STUDY)
    out = base / "results"
    assert main(["run", str(study), "--out", str(out), "--workers", "1", "-q"]) == 0
    return out


def test_report_command_on_a_stored_study(study_dir, capsys):
    from frozenlab.study.store import load_results

    assert main(["report", str(study_dir)]) == 0
    printed = capsys.readouterr().out
    for n in (1, 3, 5):
        assert f"Table {n} " in printed
    assert "report.html" in printed and "claim 5: no data" not in printed
    checked = [line for line in printed.splitlines() if line.startswith("claim ")]
    assert checked and all(not line.endswith("no data") for line in checked)
    assert any(line.startswith("claims ") and line.endswith(": not checked on this study "
                                                            "(report.md says what each needs)")
               for line in printed.splitlines()), printed
    out = study_dir / "report"
    for name in ("report.html", "report.md", "tables.md", "tables.csv", "claims.json"):
        assert (out / name).is_file()
    results = load_results(study_dir)
    csv = pd.read_csv(out / "tables.csv")
    row = csv[(csv["table"] == 3) & (csv["environment"] == "valid")
              & (csv["metric"] == "ratio_reaching")].iloc[0]
    cell = results[(results["algorithm"] == "sarsa") & (results["environment"] == "valid")]
    assert row["mean"] == pytest.approx(cell["ratio_reaching"].mean(), rel=1e-9)
    assert row["report"] == 0.925
    assert len(list((out / "figures").glob("*.png"))) == 9 + 3 + 3 + 3 + 1 + 1


def test_ctrl_c_in_the_report_says_interrupted(study_dir, tmp_path, capsys, monkeypatch):
    """Ctrl-C while the report is built: status 130 and one line, no traceback (Typer turns
    the KeyboardInterrupt into an exit status)."""
    import frozenlab.report

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(frozenlab.report, "make_report", interrupted)
    assert main(["report", str(study_dir), "--out", str(tmp_path / "r")]) == 130
    assert one_line_error(capsys.readouterr().err) == "frozenlab: error: interrupted"


def test_report_script_ends_normally_with_its_output_whole(study_dir, tmp_path):
    """As a script, ``frozenlab report`` returns normally (``sys.exit``), done or failed: its
    whole output reaches the pipe, the atexit handlers run, then the interpreter's teardown
    (an object of ``__main__`` is deleted)."""
    import subprocess
    import sys

    def script(directory) -> subprocess.CompletedProcess:
        code = ("import atexit, sys\n"
                "atexit.register(lambda: sys.stderr.write('atexit ran\\n'))\n"
                "class Gone:\n"
                "    def __del__(self):\n"
                "        sys.stderr.write('teardown\\n')\n"
                "gone = Gone()\n"
                "from frozenlab.cli import main\n"
                f"sys.argv = ['frozenlab', 'report', {str(directory)!r}, '--out', "
                f"{str(tmp_path / 'r')!r}, '--json']\n"
                "main()\n")
        return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              timeout=300)

    done = script(study_dir)
    assert done.returncode == 0, done.stderr
    assert done.stderr.endswith("atexit ran\nteardown\n"), done.stderr
    built = json.loads(done.stdout)  # the whole of it
    assert built["html"] == str(tmp_path / "r" / "report.html")
    for path in (built["html"], built["markdown"], built["claims_json"], *built["figures"]):
        assert Path(path).stat().st_size > 0, path
    failed = script(tmp_path / "missing")
    assert failed.returncode == 1 and "does not exist" in failed.stderr
    assert failed.stderr.endswith("atexit ran\nteardown\n")


@pytest.fixture(scope="module")
def study_dir_full(tmp_path_factory):
    """The same study, stored with every episode's trace."""
    base = tmp_path_factory.mktemp("run_full")
    study = base / "tiny.toml"
    study.write_text(STUDY)
    out = base / "results"
    assert main(["run", str(study), "--out", str(out), "--workers", "1", "-q", "--traces",
                 "full"]) == 0
    return out


@pytest.mark.slow
def test_report_on_binned_and_full_stores(study_dir, study_dir_full, tmp_path):
    """Both kinds of store give the same report: tables and claims from the summaries, Figure 11
    from the trace (stored, or recomputed from the run's config and checked against its Q), and
    with 150 episodes (bins of one episode) the same learning curves."""
    from frozenlab.study.store import load_curves, load_results, load_trace

    binned, full = load_results(study_dir), load_results(study_dir_full)
    stable = [c for c in binned.columns if c not in ("elapsed_seconds", "steps_per_second")]
    assert binned[stable].equals(full[stable])
    rid = binned["run_id"].iloc[0]
    assert load_curves(study_dir, rid).equals(load_curves(study_dir_full, rid))
    assert load_trace(study_dir, rid, recompute=True).equals(load_trace(study_dir_full, rid))
    a = make_report(study_dir, tmp_path / "a", dpi=40)
    b = make_report(study_dir_full, tmp_path / "b", dpi=40)
    tables = [(tmp_path / d / "tables.csv").read_text() for d in ("a", "b")]
    assert tables[0] == tables[1]
    assert [c.to_dict() for c in a.claims] == [c.to_dict() for c in b.claims]
    names = sorted(p.name for p in a.figures)
    assert names == sorted(p.name for p in b.figures)
    assert sum(n.startswith("fig11_") for n in names) == 9
    for name in names:
        if name.startswith(("fig11_", "curves_")):
            assert (tmp_path / "a" / "figures" / name).read_bytes() == \
                (tmp_path / "b" / "figures" / name).read_bytes(), name


def test_recompute_traces_in_order_on_processes_as_a_full_store_keeps_them(
        study_dir, study_dir_full, monkeypatch):
    """``store.recompute_traces`` trains binned runs again, here or on two processes: the
    arrays a full store keeps of the same runs (values and dtypes), in the order asked; a Q
    table that differs from the stored one is an error; closing it early ends its workers."""
    import multiprocessing
    import os

    from frozenlab.study import compute, store

    ids = list(store.load_results(study_dir)["run_id"])[::-3]  # out of the store's order
    names = [name for name, _dtype in store.TRACE_ARRAYS]
    kept = store.load_arrays(study_dir_full, ids, [f"trace.{n}" for n in names])
    for workers in (1, 2):
        got = list(store.recompute_traces(study_dir, ids, workers))
        assert [rid for rid, _ in got] == ids
        for rid, arrays in got:
            for name in names:
                want = kept[rid][f"trace.{name}"]
                if want is None:
                    assert arrays[name] is None, (rid, name)
                else:
                    assert arrays[name].dtype == want.dtype and np.array_equal(
                        arrays[name], want, equal_nan=True), (rid, name)
    before = set(multiprocessing.active_children())
    running = store.recompute_traces(study_dir, ids, 2)
    next(running)
    workers = set(multiprocessing.active_children()) - before
    assert len(workers) == 2
    running.close()
    for proc in workers:  # gone (the pool's own thread may be the one that reaps them)
        proc.join(10)
        with pytest.raises(ProcessLookupError):
            os.kill(proc.pid, 0)

    real = compute.compute_result

    def other_bits(config):
        result = real(config)
        result.q[0, 0] += 1e-12
        return result

    monkeypatch.setattr(compute, "compute_result", other_bits)
    with pytest.raises(store.StoreError, match="its Q table differs"):
        list(store.recompute_traces(study_dir, ids[:1]))


@pytest.mark.slow
def test_report_recomputes_figure11_runs_on_processes(study_dir, study_dir_full, tmp_path,
                                                      monkeypatch):
    """With Figure 11's runs recomputed on two processes, the report of a binned store draws
    the Figure 11s of the full store, byte for byte; a bad number of processes is refused."""
    from frozenlab.report import runs
    from frozenlab.study import compute

    monkeypatch.setattr(runs, "PARALLEL_STEPS", 0)
    asked = []
    real = compute.compute_results

    def spy(configs, workers=1):
        asked.append((len(configs), workers))
        return real(configs, workers)

    monkeypatch.setattr(compute, "compute_results", spy)
    a = make_report(study_dir, tmp_path / "a", dpi=40, recompute_workers=2)
    assert asked == [(9, 2)]  # the 9 representatives, on two processes
    make_report(study_dir_full, tmp_path / "b", dpi=40)
    names = sorted(p.name for p in a.figures if p.name.startswith("fig11_"))
    assert len(names) == 9
    for name in names:
        assert (tmp_path / "a" / "figures" / name).read_bytes() == \
            (tmp_path / "b" / "figures" / name).read_bytes(), name
    for bad in (0, 1.5, True, "2"):
        with pytest.raises(ValueError, match="recompute_workers: expected an integer >= 1"):
            make_report(study_dir, tmp_path / "c", recompute_workers=bad)


def test_report_curves_from_wide_bins(tmp_path):
    """A binned store whose bins hold several episodes still gives its learning curves."""
    study = tmp_path / "wide.toml"
    study.write_text(STUDY.replace("episodes = 150", "episodes = 600").replace(
        'algorithms = ["mc", "sarsa", "q_learning"]', 'algorithms = ["q_learning"]'))
    out = tmp_path / "results"
    assert main(["run", str(study), "--out", str(out), "--workers", "1", "-q"]) == 0
    built = make_report(out, tmp_path / "r", dpi=40)
    assert sum(p.name.startswith("curves_") for p in built.figures) == 3
    for path in built.figures:
        with Image.open(path) as img:
            img.verify()


def test_report_command_json_and_out(study_dir, tmp_path, capsys):
    out = tmp_path / "elsewhere"
    assert main(["report", str(study_dir), "--out", str(out), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["html"] == str(out / "report.html") and Path(data["html"]).is_file()
    assert len(data["tables"]) == 3 and len(data["claims"]) == 5


def test_report_command_bad_directories(tmp_path, study_dir, capsys):
    empty_study = tmp_path / "empty_study"
    empty_study.mkdir()
    (empty_study / "study.json").write_text((study_dir / "study.json").read_text())
    afile = tmp_path / "file.txt"
    afile.write_text("x")
    empty = tmp_path / "empty"
    empty.mkdir()
    for bad, words in ((tmp_path / "missing", "does not exist"), (afile, "not a directory"),
                       (empty, "not a frozenlab study"), (empty_study, "no finished runs")):
        code = main(["report", str(bad)])
        err = capsys.readouterr().err
        assert code != 0, bad
        assert err.startswith("frozenlab: error:") and err.count("\n") == 1, err
        assert words in err, err
        assert not (bad / "report").exists() or bad == afile


def test_slippery_lake_and_free_environment_names(tmp_path):
    """A study of its own: a slippery environment with a bracketed name, one algorithm."""
    source = MemorySource()
    for seed in (0, 1):
        result = frozenlab.train("q_learning", "4x4", episodes=150, seed=seed, slip=0.2)
        source.add(result, lake="4x4", environment="slippery[slip=0.2]")
    built = make_report(tmp_path, tmp_path / "r", source=source, dpi=40)
    names = sorted(p.name for p in built.figures)
    assert "fig11_q_learning_4x4_slippery-slip-0.2.png" in names
    assert [t for t in built.tables["table"].unique()] == [5]
    assert {c.verdict for c in built.claims} == {NO_DATA}
    for path in built.figures:
        with Image.open(path) as img:
            img.verify()


def test_the_headline_opens_the_comparison_and_its_object_is_in_measurements(built):
    """The count with its null opens the tables (report.md and tables.md), inside_ci is the
    line under it, tables.md carries the headline section, and measurements.json's headline
    object has every key the report's sentence is made of and one row per number."""
    from frozenlab.calibration.headline import sentence

    head = json.loads(built.measurements_json.read_text())["headline"]
    assert {"numbers", "within_runs", "inside_ci", "free", "untestable", "vacuous",
            "null_within_runs", "null_inside_ci", "pit", "baseline", "per_number"} <= set(head)
    assert {"algorithm", "lake", "environment", "metric", "report", "low", "high", "width",
            "pit", "within_runs", "inside_ci", "free", "untestable", "vacuous"} <= set(
                head["per_number"][0])
    assert head["null_within_runs"]["draws"] >= 1000
    line = sentence(head)
    md = built.markdown.read_text()
    tables = built.tables_md.read_text()
    assert md.split("## Tables\n\n", 1)[1].startswith(f"**{line}**\n\nInside our 95% intervals")
    assert tables.startswith(line + "\n\nInside our 95% intervals")
    assert "## The headline and its null" in tables and "| row | number | report |" in tables
    # the count, recounted from the per-number rows
    testable = [r for r in head["per_number"] if not r["trivial"] and not r["untestable"]]
    assert head["within_runs"] == sum(r["within_runs"] for r in testable)
    assert head["numbers"]["testable"] == len(testable)
