"""What the README states about the package's constants is what the package holds."""

from __future__ import annotations

from pathlib import Path

from frozenlab.model import REWARD_SCHEMES

README = Path(__file__).parents[1] / "README.md"


def test_the_readme_states_the_rewards_of_the_environments():
    text = " ".join(README.read_text(encoding="utf-8").split())
    goal, hole, step = REWARD_SCHEMES["original"]
    assert f"the original reward (+{goal:g} at the frisbee, {hole:g} in a hole, {step:g} a step)" \
        in text
    goal, hole, step = REWARD_SCHEMES["reshaped"]
    assert f"a reshaped reward (+{goal:g}, {hole:g}, {step:g} a step)" in text


def test_the_train_and_show_commands_run_as_shown_in_a_folder_of_ones_own(tmp_path, capsys,
                                                                          monkeypatch):
    """Issue 19 (found 7): the README's `frozenlab show --policy q10.npz --out docs/...` failed
    outside the repository. The commands of its train block run as they are in an empty
    folder, and the table under them holds what the run's --json summary says."""
    import json
    import re
    import shlex

    from frozenlab.cli import main

    text = README.read_text(encoding="utf-8")
    block = text.split("<!-- BEGIN train-table -->", 1)[1].split("<!-- END train-table -->")[0]
    commands = [shlex.split(line[2:]) for line in block.splitlines() if line.startswith("$ ")]
    assert [c[:2] for c in commands] == [["frozenlab", "train"], ["frozenlab", "show"]]
    monkeypatch.chdir(tmp_path)
    for command in commands:
        assert main(command[1:]) == 0, capsys.readouterr().err
    for name in ("q10.npz", "q-learning-10x10-path.png", "q-learning-10x10.gif"):
        assert (tmp_path / name).is_file(), name
    capsys.readouterr()
    assert main([*commands[0][1:], "--save", "again.npz", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    shown = dict(re.findall(r"^\| ([^|]+?) \| ([^|]+?) \|$", block, re.MULTILINE))
    assert shown["ratio of reaching"] == f"{summary['ratio_reaching']:.4f}"
    assert shown["episodes to correct policy"] == f"{summary['episodes_to_correct']:,}"


def test_the_valid_actions_environment_takes_the_original_reward():
    """The README says the valid-actions environment keeps the original reward: so do the
    report's study and the common environments of a study file."""
    import tomllib

    import frozenlab.study as study

    text = " ".join(README.read_text(encoding="utf-8").split())
    assert "valid actions only (the original reward, the robot offered only the moves" in text
    for name in ("report.toml", "common.toml"):
        with open(Path(study.__file__).parent / name, "rb") as fh:
            valid = tomllib.load(fh)["environments"]["valid"]
        assert (valid["rewards"], valid["actions"]) == ("original", "valid"), name


def _schedule_values(text: str) -> tuple[list[str], list[str]]:
    """The values the README offers for ``--epsilon`` and ``--alpha`` both, and for α only."""
    import re

    flat = " ".join(text.split())
    both, alpha_only = re.search(r"`--epsilon` and `--alpha` \(([^;]*); for α also ([^)]*)\)",
                                 flat).groups()
    return re.findall(r"`([^`]+)`", both), re.findall(r"`([^`]+)`", alpha_only)


def test_the_schedules_the_readme_offers_are_the_ones_train_takes(capsys):
    """Issue 19 (found 7): the README offered `visit_count` for --epsilon, which is for α only.
    Each value it offers for both runs as either; the α-only ones run as α and are refused
    for ε in one line."""
    from frozenlab.cli import main

    both, alpha_only = _schedule_values(README.read_text(encoding="utf-8"))
    assert both and alpha_only == ["visit_count"]
    run = ["train", "-a", "q-learning", "-m", "4x4", "-n", "20", "--json"]
    for value in both:
        for option in ("--epsilon", "--alpha"):
            assert main([*run, option, value]) == 0, (option, value, capsys.readouterr().err)
    for value in alpha_only:
        assert main([*run, "--alpha", value]) == 0, capsys.readouterr().err
        capsys.readouterr()
        assert main([*run, "--epsilon", value]) == 1
        (line,) = capsys.readouterr().err.splitlines()
        assert line == f"frozenlab: error: epsilon: a {value} schedule is for alpha only"


def test_the_speed_table_holds_both_lakes_as_the_generator_writes_them():
    """Issue 19 (found 3): the README's speed figures were all for deterministic lakes. Its
    bench-table block has the generator's two tables (docs/update_readme.py: 10x10, and 8x8
    with slip 0.2), each with every learner and the Gymnasium loop, and each ratio is the
    row's speed over the loop's, to the rounding of the printed numbers."""
    import re

    from frozenlab.algorithms import ALGORITHMS, LABELS

    text = README.read_text(encoding="utf-8")
    block = text.split("<!-- BEGIN bench-table -->", 1)[1].split("<!-- END bench-table -->")[0]
    tables = [t for t in block.strip().split("\n\n") if t.startswith("| learner")]
    heads = [t.splitlines()[0] for t in tables]
    assert heads == ["| learner (10x10, trace on) | M steps/s | × Gymnasium loop |",
                     "| learner (8x8, slip 0.2, trace and exact greedy check on) | M steps/s | "
                     "× Gymnasium loop |"]
    for table in tables:
        rows = [re.fullmatch(r"\| (.+) \| ([\d.]+) \| ([\d,]+)× \|", line)
                for line in table.splitlines()[2:]]
        assert all(rows), table
        labels = [r.group(1) for r in rows]
        assert labels[:-1] == [LABELS[a] for a in ALGORITHMS]
        assert labels[-1].startswith("Gymnasium FrozenLake-v1 + numpy Q-learning (Python loop)")
        base = float(rows[-1].group(2))
        for r in rows[:-1]:
            speed, ratio = float(r.group(2)), float(r.group(3).replace(",", ""))
            low, high = (speed - 0.05) / (base + 0.0005), (speed + 0.05) / (base - 0.0005)
            assert low - 0.5 <= ratio <= high + 0.5, r.group(0)


def _block(name: str) -> str:
    text = README.read_text(encoding="utf-8")
    return text.split(f"<!-- BEGIN {name} -->\n", 1)[1].split(f"<!-- END {name} -->")[0]


def test_the_c_loop_and_compile_tables_are_the_benchmarks_output():
    """The README's figures against C and for compiling were written by hand outside any
    generated block (and the compile times had gone stale: 13 s for all five learners, where
    this machine took 32–41 s). Both are now the benchmarks' printed tables
    (docs/update_readme.py), with a row for every learner."""
    import re

    from frozenlab.algorithms import ALGORITHMS, LABELS

    c_loop = _block("c-loop-table")
    assert re.match(r"10x10, [\d,]+ episodes, \d+ repeats \(seeds 0-\d+\); the C loop's results "
                    r"equal the Q-learning kernel's bit for bit\n\n", c_loop), c_loop
    rows = {m.group(1): m.groups()[1:] for m in re.finditer(
        r"^\| ([^|]+?) \| ([\d.]+) \| ([\d.]+) \| ([\d.]+ – [\d.]+)? ?\|$", c_loop, re.M)}
    assert [label for label in rows if not label.startswith("C loop")] == \
        [LABELS[a] for a in ALGORITHMS], c_loop
    compile_times = _block("compile-table")
    labels = [m.group(1).strip() for m in re.finditer(
        r"^(\D+?) +[\d.]+s +[\d.]+s$", compile_times, re.M)]
    assert labels == [*(LABELS[a] for a in ALGORITHMS), "the three of frozenlab reproduce",
                      "all five"], compile_times


def test_the_sweep_table_is_the_benchmarks_output():
    """The sweep's throughput, typed by hand before, is docs/update_readme.py's table of
    bench_sweep.py on 2 workers and on 1: each row's runs/s is its runs over its wall time, to
    the rounding of the printed numbers."""
    import re

    block = _block("sweep-table")
    (runs,) = re.findall(r"^\| (\d+) runs, 4x4 \|", block, re.M)
    rows = re.findall(r"^\| (2 workers|1 process) \| ([\d.]+) s \| ([\d,]+) \| [\d.]+ \| "
                      r"[\d.]+× \|$", block, re.M)
    assert [who for who, *_ in rows] == ["2 workers", "1 process"], block
    for _, seconds, per_second in rows:
        assert abs(int(runs) / float(seconds) - int(per_second.replace(",", ""))) <= \
            int(runs) / float(seconds) ** 2 * 0.005 + 0.5
    assert re.search(r"One kernel ran at [\d.]+–[\d.]+ M steps/s", block), block


def test_the_store_table_is_the_benchmarks_output():
    """The README's bytes per run, typed by hand before (3.5 kB a binned run of the `common`
    study, where the store now takes 2.6 kB), is bench_store.py's table: both studies, both
    ways, full traces costing more than binned runs."""
    import re

    block = _block("store-table")
    rows = re.findall(r"^\| (the sweep below|the `common` study) \(([\d,]+) runs: [^)]+\) \| "
                      r"([\d.]+) kB \| ([\d.]+) kB \|$", block, re.M)
    assert [name for name, *_ in rows] == ["the sweep below", "the `common` study"], block
    assert all(float(binned) < float(full) for *_, binned, full in rows), block
    assert re.search(r"A sweep of 100,000 binned runs is [\d,]+–[\d,]+ MB", block), block
