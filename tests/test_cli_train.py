"""frozenlab train: the table, --json, --save; bad input gives one line and a non-zero exit."""

from __future__ import annotations

import json
import os
import re

import numpy as np
import pytest

from frozenlab import train
from frozenlab.cli import main
from frozenlab.defaults import train_defaults
from frozenlab.training import TrainingResult
from helpers import assert_same_bits, default_sigint, one_line_error


def test_train_json_matches_the_api(capsys):
    assert main(["train", "-a", "sarsa", "--map", "4x4", "-n", "400", "--seed", "3", "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    # the command line's defaults are train_defaults(), Q's start value included
    direct = train("sarsa", "4x4", episodes=400, seed=3,
                   **train_defaults("sarsa", 400)).summary()
    for key in ("ratio_reaching", "ratio_falling", "episodes_to_correct", "final_path_length",
                "success_probability", "steps"):
        assert printed[key] == direct[key]


def test_train_table_and_save(tmp_path, capsys):
    out = tmp_path / "run.npz"
    assert main(["train", "-a", "q-learning", "-n", "500", "--rewards", "reshaped",
                 "--actions", "valid", "--save", str(out)]) == 0
    text = capsys.readouterr().out
    assert "ratio of reaching" in text and "Q-learning" in text
    loaded = TrainingResult.load(out)
    direct = train("q_learning", "4x4", episodes=500, seed=0, rewards="reshaped",
                   actions="valid", **train_defaults("q_learning", 500))
    assert_same_bits(loaded, direct)  # Q and every per-episode array, through the .npz
    assert loaded.config["actions"] == "valid"
    assert loaded.summary()["final_path_length"] == direct.summary()["final_path_length"]


@pytest.mark.parametrize("args,needle", [
    (["-a", "ppo"], "algorithm: unknown 'ppo'"),
    (["--map", "nowhere.txt"], "not a built-in map"),
    (["--episodes", "0"], "episodes: expected an integer >= 1"),
    (["--alpha", "2"], "alpha: value = 2 is outside"),
    (["--epsilon", "linear:1"], "needs 'end'"),
    (["--rewards", "1,2"], "--rewards: expected original, reshaped or GOAL,HOLE,STEP"),
    (["--actions", "some"], "--actions: expected all or valid"),
    (["--slip", "1.5"], "slip: expected a probability"),
    (["--save", "/nonexistent-dir/run.npz"], "does not exist"),
    (["--episodes", "many"], "Invalid value for '--episodes'"),
    # options that would do nothing (review of issue 19)
    (["--check-every", "5"], "--check-every 5: for a slippery lake (--slip P > 0)"),
    (["-a", "q-learning", "--every-visit"], "--every-visit: for Monte Carlo only (-a mc)"),
])
def test_bad_input_one_line(args, needle, capsys, tmp_path):
    code = main(["train", "-n", "5", *args])
    err = capsys.readouterr().err
    assert code != 0
    assert needle in one_line_error(err)


def test_version_is_the_installed_one(capsys):
    from importlib.metadata import version

    import frozenlab

    assert main(["--version"]) == 0
    assert capsys.readouterr().out == f"frozenlab {version('frozenlab')}\n"
    assert frozenlab.__version__ == version("frozenlab")
    assert "annotations" not in dir(frozenlab)  # no __future__ name among the package's
    import frozenlab.plain

    assert "annotations" not in dir(frozenlab.plain)  # nor among the students' module's


def test_help_lists_every_command_in_order_with_its_whole_summary(capsys):
    """`frozenlab --help` lists the commands one run first, studies next, then the report's
    tools (``COMMAND_ORDER``, which names every command), each with a summary Click does not
    cut off."""
    from typer.main import get_command

    from frozenlab.cli._app import COMMAND_ORDER, app

    group = get_command(app)
    assert sorted(group.commands) == sorted(COMMAND_ORDER)  # type: ignore[attr-defined]
    assert main(["--help"]) == 0
    lines = capsys.readouterr().out.split("Commands:\n", 1)[1].splitlines()
    listed = [line.split()[0] for line in lines if line.startswith("  ") and
              not line.startswith("   ")]
    assert listed == list(COMMAND_ORDER)
    assert "..." not in "\n".join(lines)


def test_rewards_as_text_are_read_once_for_train_and_the_command_line():
    from frozenlab.model import resolve_rewards

    assert resolve_rewards("10,-5,-0.1") == (10.0, -5.0, -0.1)
    for bad in ("10,-5", "10,x,0", "1,nan,0", "1,2,3,4"):
        with pytest.raises(ValueError, match=r"^rewards: expected 'original', 'reshaped' or "
                                             r"three finite numbers GOAL,HOLE,STEP, got "):
            resolve_rewards(bad)
    text = train("q_learning", "4x4", episodes=30, seed=1, rewards="10,-5,-0.1")
    triple = train("q_learning", "4x4", episodes=30, seed=1, rewards=(10, -5, -0.1))
    assert text.config == triple.config and text.q.tobytes() == triple.q.tobytes()


@pytest.mark.parametrize("map_name,episodes", [("4x4", 3000), ("10x10", 20_000)])
def test_default_episodes_depend_on_the_lake(map_name, episodes, capsys):
    assert main(["train", "-a", "q-learning", "-m", map_name, "--json"]) == 0
    out = capsys.readouterr()
    summary = json.loads(out.out)
    assert summary["episodes"] == episodes and summary["found_correct"]
    assert out.err == ""  # the policy reaches the goal: no note
    direct = train("q_learning", map_name, episodes=episodes, seed=0,
                   **train_defaults("q_learning", episodes)).summary()
    assert summary["ratio_reaching"] == direct["ratio_reaching"]


def test_help_states_the_default_episodes(capsys):
    assert main(["train", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "default: 3000 on a lake of at most 16 cells" in text and "20000" in text


@pytest.mark.parametrize("as_json", [False, True])
def test_a_policy_that_misses_the_goal_gets_a_note(as_json, capsys):
    args = ["train", "-a", "sarsa", "-n", "3", "--seed", "1", "--alpha", "0.1"]
    # the same run through the API: its greedy policy does not reach the goal
    direct = train("sarsa", "4x4", episodes=3, seed=1, alpha=0.1,
                   q_init=train_defaults("sarsa", 3)["q_init"]).summary()
    assert direct["success_probability"] == 0 and direct["final_path_length"] is None
    assert main(args + (["--json"] if as_json else [])) == 0
    out = capsys.readouterr()
    lines = out.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("frozenlab: note: the final greedy policy "
                                                   "does not reach the goal after 3 episodes")
    assert "--episodes 6" in lines[0] and "leave out --gamma, --alpha" in lines[0]
    if as_json:
        assert json.loads(out.out)["success_probability"] == 0  # stdout: JSON only
    else:
        assert "ratio of reaching" in out.out


def test_the_note_without_own_settings_points_to_the_shown_length(capsys):
    assert main(["train", "-a", "double-q", "-m", "10x10", "-n", "20", "--json"]) == 0
    err = capsys.readouterr().err
    assert "train longer (--episodes 20,000)" in err
    assert "every seed of the evidence at 20,000 episodes" in err


@pytest.mark.parametrize("algorithm,note", [("sarsa", True), ("q_learning", False)])
def test_a_slippery_lake_notes_a_policy_far_from_the_optimal_value(algorithm, note, capsys):
    """On Gymnasium's 8x8 lake with slip 0.2 the defaults leave SARSA with a policy worth
    nothing and Q-learning near the optimum (docs/defaults.md): the note says how far SARSA's
    is, with this run's own numbers, the value computed again by exact policy evaluation; none
    for Q-learning."""
    from frozenlab.model import TabularModel
    from frozenlab.planning import evaluate_policy, value_iteration

    args = ["train", "-a", algorithm, "-m", "8x8", "--slip", "0.2", "--json"]
    assert main(args) == 0
    out = capsys.readouterr()
    summary = json.loads(out.out)  # stdout: the JSON only
    direct = train(algorithm, "8x8", episodes=20_000, seed=0, slip=0.2,
                   **train_defaults(algorithm, 20_000))
    model = TabularModel.from_lake("8x8", slip=0.2)
    value = evaluate_policy(model, direct.greedy_policy(), 0.99).value_start
    best = float(model.start @ value_iteration(model, 0.99).v)
    assert summary["pct_of_optimal_value"] == pytest.approx(100 * value / best, abs=1e-6)
    if not note:
        assert summary["pct_of_optimal_value"] >= 90 and out.err == ""
        return
    assert summary["pct_of_optimal_value"] < 90
    (line,) = out.err.splitlines()
    assert line.startswith("frozenlab: note: the final greedy policy's value from the start "
                           f"is {summary['pct_of_optimal_value']:.3g}% of the optimal value "
                           "(γ 0.99; it reaches the goal with probability "
                           f"{summary['success_probability']:.3g}, the best policy with 1) "
                           "after 20,000 episodes")
    assert line.endswith("Q-learning comes nearest the optimum with them (-a q-learning; "
                         "docs/defaults.md)")


def test_monte_carlo_on_10x10_says_what_the_evidence_found(capsys):
    assert main(["train", "-a", "mc", "-m", "10x10", "-n", "200", "--json"]) == 0
    out = capsys.readouterr()
    assert json.loads(out.out)["found_correct"] is False
    assert "Monte Carlo on the 10x10 lake found a correct policy in no seed" in out.err
    assert "try a TD learner (-a q-learning)" in out.err and len(out.err.splitlines()) == 1


# --------------------------------------------------------------------------- slippery lakes
def test_a_lake_outside_the_evidence_gets_no_claim_of_it(capsys):
    """The deterministic note speaks of the evidence only on the lakes it has (4x4, 10x10):
    on Gymnasium's 8x8 it says to train longer and what the evidence covers (review of issue
    19: it claimed every seed of the evidence for a lake of this size)."""
    assert main(["train", "-a", "sarsa", "-m", "8x8", "-n", "20", "--json"]) == 0
    (line,) = capsys.readouterr().err.splitlines()
    assert line.endswith("after 20 episodes; train longer (--episodes 40); the defaults' "
                         "evidence covers the 4x4 and 10x10 lakes (docs/defaults.md)")


def test_check_every_reaches_train(capsys):
    args = ["train", "-a", "expected-sarsa", "-m", "4x4", "--slip", "0.2", "-n", "300",
            "--seed", "2", "--json"]
    for every in (None, 1, 25):
        assert main(args + ([] if every is None else ["--check-every", str(every)])) == 0
        printed = json.loads(capsys.readouterr().out)
        direct = train("expected_sarsa", "4x4", episodes=300, seed=2, slip=0.2,
                       check_every=every, **train_defaults("expected_sarsa", 300))
        for key in ("episodes_to_correct", "correct_late", "first_correct", "ratio_reaching"):
            assert printed[key] == direct.summary()[key], (every, key)
    assert main(["train", "-n", "5", "--slip", "0.2", "--check-every", "0"]) == 1
    assert "--check-every 0: expected an integer >= 1" in one_line_error(capsys.readouterr().err)


def test_the_table_says_how_often_the_slippery_check_ran(capsys):
    assert main(["train", "-a", "q-learning", "--slip", "0.2", "-n", "200", "--seed", "1"]) == 0
    direct = train("q_learning", "4x4", episodes=200, seed=1, slip=0.2,
                   **train_defaults("q_learning", 200))
    text = " ".join(capsys.readouterr().out.split())
    assert (f"success probability computed exactly after {direct.greedy_checks} episodes (as "
            "the checks' budget allows") in text


# --------------------------------------------------------------------------- learning curves
def _moving(values: np.ndarray, window: int) -> np.ndarray:
    """The trailing-window mean of each episode, by hand."""
    return np.array([values[max(0, i - window + 1):i + 1].mean() for i in range(len(values))])


@pytest.mark.parametrize("slip", [0.0, 0.2])
def test_curves_are_written_as_the_png_of_the_runs_curves(tmp_path, capsys, slip):
    from matplotlib.lines import Line2D
    from PIL import Image

    from frozenlab.curves import curves_data, curves_figure, curves_points

    out = tmp_path / "curves.png"
    assert main(["train", "-a", "sarsa", "-n", "500", "--seed", "3", "--slip", str(slip),
                 "--curves", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["curves"] == str(out)
    with Image.open(out) as image:
        assert image.format == "PNG" and image.size == (990, 880)  # 9 x 8 inches at 110 dpi
        image.verify()
    direct = train("sarsa", "4x4", episodes=500, seed=3, slip=slip,
                   **train_defaults("sarsa", 500))
    data = curves_data(direct)
    assert data["window"] == 100 and np.array_equal(curves_points(500), np.arange(500))
    reached = (direct.outcomes == 1).astype(float)
    fell = (direct.outcomes == 2).astype(float)
    np.testing.assert_allclose(data["reaching"], _moving(reached, 100), rtol=0, atol=1e-12)
    np.testing.assert_allclose(data["falling"], _moving(fell, 100), rtol=0, atol=1e-12)
    np.testing.assert_allclose(data["length"], _moving(direct.lengths.astype(float), 100),
                               rtol=0, atol=1e-9)
    fig = curves_figure(direct)
    ax_out, ax_len, ax_greedy = fig.axes[:3]
    lines = {ax: [a for a in ax.get_children() if isinstance(a, Line2D) and len(a.get_xdata())
                  == 500] for ax in (ax_out, ax_len, ax_greedy)}
    np.testing.assert_array_equal(lines[ax_out][0].get_ydata(), data["reaching"])
    np.testing.assert_array_equal(lines[ax_out][1].get_ydata(), data["falling"])
    np.testing.assert_array_equal(lines[ax_len][0].get_ydata(), data["length"])
    np.testing.assert_array_equal(lines[ax_out][0].get_xdata(), np.arange(1, 501))
    greedy = lines[ax_greedy][0].get_ydata()
    if slip:
        np.testing.assert_array_equal(greedy, direct.greedy_success.astype(float))
    else:
        walk = direct.greedy_lengths.astype(float)
        np.testing.assert_array_equal(greedy, np.where(walk >= 0, walk, np.nan))


def test_a_long_run_is_drawn_at_some_hundred_points_with_a_wider_window():
    from frozenlab.curves import curves_data, curves_points, curves_window

    assert curves_window(50) == 50 and curves_window(20_000) == 100
    assert curves_window(1_000_000) == 5000
    at = curves_points(100_000)
    assert at[0] == 0 and at[-1] == 99_999 and 550 <= len(at) <= 600
    result = train("q_learning", "4x4", episodes=30_000, seed=0)
    data = curves_data(result)
    reached = (result.outcomes == 1).astype(float)
    k = int(curves_points(30_000)[300])
    assert data["episode"][300] == k + 1
    assert data["reaching"][300] == pytest.approx(reached[k - 149:k + 1].mean(), abs=1e-12)


@pytest.mark.parametrize("path,needle", [
    ("curves.svg", "--curves: expected a .png file name, got"),
    ("missing/curves.png", "--curves: folder"),
])
def test_bad_curves_paths_are_refused_before_the_run(tmp_path, capsys, path, needle):
    assert main(["train", "-n", "5", "--curves", str(tmp_path / path)]) == 1
    assert needle in one_line_error(capsys.readouterr().err)
    assert not any(tmp_path.iterdir())


# --------------------------------------------------------------------------- long runs
#: The run of issue 19 that could not be stopped: about 20 s on an idle core.
LONG = ["train", "-a", "mc", "-m", "10x10", "-n", "6000000"]


def _read_until(proc, stream, pattern: str, timeout: float = 120.0) -> str:
    """What ``stream`` (a pipe or a pseudo-terminal's file descriptor) gives until it holds
    ``pattern``, within ``timeout`` seconds."""
    import selectors
    import time

    fd = stream if isinstance(stream, int) else stream.fileno()
    seen = b""
    selector = selectors.DefaultSelector()
    selector.register(fd, selectors.EVENT_READ)
    deadline = time.monotonic() + timeout
    while pattern.encode() not in seen:
        assert time.monotonic() < deadline, f"no {pattern!r} in {timeout} s: {seen[-500:]!r}"
        assert proc.poll() is None, f"ended first: {seen[-500:]!r}"
        if selector.select(timeout=0.5):
            seen += os.read(fd, 65536)
    selector.close()
    return seen.decode(errors="replace")


@pytest.mark.slow
def test_ctrl_c_stops_a_long_run_with_one_line_and_no_file(tmp_path):
    """Status 130 within seconds of the SIGINT (the run would take about 20 s more), the
    progress lines and then one error line on stderr, no traceback, no --save file, no
    temporary file left."""
    import signal
    import subprocess
    import time

    from helpers import frozenlab_cmd

    saved = tmp_path / "run.npz"
    proc = subprocess.Popen(frozenlab_cmd(*LONG, "--save", str(saved)), cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            preexec_fn=default_sigint)
    try:
        first = _read_until(proc, proc.stderr, "\n")  # a progress line: the run is going
        sent = time.monotonic()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    stopped = time.monotonic() - sent
    assert proc.returncode == 130, err
    lines = (first + err.decode()).splitlines()
    assert lines[-1] == "frozenlab: error: interrupted"
    assert all(re.match(r"frozenlab train: [\d,]+/6,000,000 episodes \(\d+%\), ", line)
               for line in lines[:-1]) and len(lines) >= 2, lines
    assert "Traceback" not in err.decode() and out == b""
    assert stopped < 10, stopped
    assert list(tmp_path.iterdir()) == []  # neither the result nor a temporary file


@pytest.mark.slow
def test_quiet_shows_no_progress_and_ctrl_c_still_stops(tmp_path):
    import signal
    import subprocess
    import time

    from helpers import frozenlab_cmd

    proc = subprocess.Popen(frozenlab_cmd(*LONG, "-q"), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, preexec_fn=default_sigint)
    try:
        time.sleep(6)  # long enough for progress lines, were there any
        assert proc.poll() is None
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130 and err.decode() == "frozenlab: error: interrupted\n"


@pytest.mark.slow
def test_a_terminal_gets_a_bar_for_a_long_run_and_none_for_a_short_one():
    import pty
    import signal
    import subprocess

    from helpers import frozenlab_cmd

    env = {**os.environ, "COLUMNS": "120", "TERM": "xterm"}
    master, slave = pty.openpty()
    short = subprocess.run(frozenlab_cmd("train", "-n", "300", "--json"), stdout=subprocess.PIPE,
                           stderr=slave, env=env, timeout=120)
    assert short.returncode == 0
    os.set_blocking(master, False)
    try:
        leftover = os.read(master, 65536)
    except BlockingIOError:
        leftover = b""
    assert leftover == b""  # nothing drawn for a 0.01 s run
    os.set_blocking(master, True)
    proc = subprocess.Popen(frozenlab_cmd(*LONG), stdout=subprocess.PIPE, stderr=slave, env=env,
                            preexec_fn=default_sigint)
    os.close(slave)
    try:
        drawn = _read_until(proc, master, "elapsed")
        assert "episodes" in drawn and "/6000000" in drawn  # Rich's bar: done/total
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=60)
        rest = b""
        while True:
            try:
                chunk = os.read(master, 65536)
            except OSError:  # the terminal's other side is closed
                break
            if not chunk:
                break
            rest += chunk
    finally:
        proc.kill()
        os.close(master)
    assert proc.returncode == 130
    assert "frozenlab: error: interrupted" in rest.decode(errors="replace")
