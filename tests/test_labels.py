"""Every schedule label frozenlab prints reads back: into the one parser
(``Schedule.coerce``), into a study file, into ``train()`` and into ``frozenlab train``; a bad
schedule in Python is one line that names the key."""

from __future__ import annotations

import json
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from frozenlab import TrainingResult, train
from frozenlab.cli import main
from frozenlab.schedules import Schedule, number_label
from frozenlab.study import parse_study
from frozenlab.study.ids import parse_setting_id, setting_label

finite = st.floats(allow_nan=False, allow_infinity=False)
unit = st.floats(min_value=0.0, max_value=1.0)
decay = st.floats(min_value=0.0, max_value=1.0, exclude_min=True)
power = st.floats(min_value=0.5, max_value=1.0, exclude_min=True)
episodes = st.integers(min_value=1, max_value=10**8)

#: Any schedule (the parser does not check ranges: any finite number must read back).
any_schedule = st.one_of(
    st.builds(Schedule.constant, finite),
    st.builds(Schedule.linear, finite, finite, episodes),
    st.builds(Schedule.exponential, finite, finite, finite),
    st.builds(Schedule.visit_count, finite),
)
#: Schedules ε may take (train() and study files check the ranges).
epsilon_schedule = st.one_of(
    st.builds(Schedule.constant, unit),
    st.builds(Schedule.linear, unit, unit, episodes),
    st.builds(Schedule.exponential, unit, decay, unit),
)


@settings(max_examples=300, deadline=None)
@given(finite)
def test_a_number_label_reads_back_to_the_same_float(x):
    assert float(number_label(x)) == x
    assert "," not in number_label(x) and "=" not in number_label(x)  # splits a setting id


@settings(max_examples=400, deadline=None)
@given(any_schedule)
def test_every_label_reads_back_to_its_schedule(s):
    assert Schedule.coerce(s.label(), "alpha") == s
    # the label a study prints for the resolved table (frozenlab.study.ids)
    assert Schedule.coerce(setting_label(s.to_dict()), "alpha") == s
    assert Schedule.coerce(s.to_dict(), "alpha") == s


@settings(max_examples=300, deadline=None)
@given(finite, finite, st.integers(min_value=1, max_value=100),
       st.integers(min_value=1, max_value=10**7))
def test_a_share_label_reads_as_a_share_of_the_training_length(start, end, percent, length):
    label = f"linear:{number_label(start)}:{number_label(end)}:{percent}%"
    table = {"kind": "linear", "start": start, "end": end, "episodes": f"{percent}%"}
    assert setting_label(table) == label  # the label a study prints for the table
    # by hand, in exact arithmetic: round half to even, at least one episode
    expected = Schedule.linear(start, end, max(1, round(Fraction(length * percent, 100))))
    assert Schedule.coerce(label, "epsilon", episodes=length) == expected
    assert Schedule.coerce(table, "epsilon", episodes=length) == expected
    with pytest.raises(ValueError, match=r"^epsilon: .* share of the training length"):
        Schedule.coerce(label, "epsilon")  # a share needs a length to be read against


def _study(value: str, episodes: int = 300) -> str:
    return (f"seeds = 1\nalgorithms = ['sarsa']\nepisodes = {episodes}\nlakes = ['4x4']\n"
            f"[hyperparameters.default]\nepsilon = [{json.dumps(value)}]\n")


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.one_of(epsilon_schedule.map(lambda s: s.label()),
                 st.tuples(unit, unit, st.integers(1, 100)).map(
                     lambda t: f"linear:{number_label(t[0])}:{number_label(t[1])}:{t[2]}%")),
       st.integers(min_value=1, max_value=5000))
def test_a_study_file_takes_every_label(label, length):
    s = parse_study(_study(label, length))
    (cell,) = s.cells
    assert cell["setting"] == f"epsilon={label}"  # the label is the setting id, as written
    (back,) = parse_setting_id(cell["setting"]).values()
    assert Schedule.coerce(cell["epsilon"], "epsilon") == \
        Schedule.coerce(back, "epsilon", episodes=length)


def test_a_study_reads_the_share_label_as_the_table():
    table = parse_study("seeds = 1\nalgorithms = ['sarsa']\nepisodes = 300\nlakes = ['4x4']\n"
                        "[hyperparameters.default]\nepsilon = [{ kind = 'linear', start = 1.0, "
                        "end = 0.01, episodes = '50%' }]\n")
    text = parse_study(_study("linear:1:0.01:50%"))
    assert table.cells == text.cells  # the same runs, with the same setting id
    assert text.cells[0]["epsilon"] == {"kind": "linear", "start": 1.0, "end": 0.01,
                                        "episodes": 150}
    with pytest.raises(ValueError, match="given twice"):  # one label: one run, once
        parse_study(_study("linear:1:0.01:50%").replace(
            '%"]', "%\", { kind = 'linear', start = 1.0, end = 0.01, episodes = '50%' }]"))


def _check_train_takes(capsys, eps: Schedule, alpha: str) -> None:
    """train() and ``frozenlab train`` given ε's label run as given ε itself."""
    label = eps.label()
    by_label = train("q_learning", "4x4", episodes=30, seed=2, epsilon=label, alpha=alpha)
    direct = train("q_learning", "4x4", episodes=30, seed=2, epsilon=eps,
                   alpha=Schedule.coerce(alpha, "alpha"))
    assert by_label.config["epsilon"] == eps.to_dict()
    np.testing.assert_array_equal(by_label.q, direct.q)
    assert main(["train", "-n", "30", "--seed", "2", "--epsilon", label, "--alpha", alpha,
                 "--q-init", "0", "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)  # read at once: capsys spans the examples
    summary = train("q_learning", "4x4", episodes=30, seed=2, epsilon=eps, alpha=alpha,
                    q_init=0.0).summary()
    for key in ("ratio_reaching", "ratio_falling", "steps", "episodes_to_correct"):
        assert printed[key] == summary[key]


@pytest.mark.parametrize("eps,alpha", [
    ("linear:1:0.01:5000", "0.1"), ("exponential:1:0.998:0.01", "visit_count"),
    ("constant:0.1", "linear:0.5:0.05:20"), ("1e-05", "visit_count:0.8"),
])
def test_train_and_the_command_line_take_the_labels_studies_print(capsys, eps, alpha):
    _check_train_takes(capsys, Schedule.coerce(eps, "epsilon"), alpha)


@pytest.mark.slow
@settings(max_examples=12, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(epsilon_schedule, st.sampled_from(["0.1", "visit_count", "linear:0.5:0.05:20",
                                          "exponential:1:0.9:0.05", "visit_count:0.8"]))
def test_train_and_the_command_line_take_every_label(capsys, eps, alpha):
    _check_train_takes(capsys, eps, alpha)


@pytest.mark.parametrize("how", ["train-table", "train-label", "cli"])
def test_train_and_the_command_line_take_a_share_label(how, capsys, tmp_path):
    table = {"kind": "linear", "start": 0.5, "end": 0.05, "episodes": "100%"}
    if how == "cli":
        saved = tmp_path / "run.npz"
        code = main(["train", "-n", "40", "--epsilon", "linear:1:0.01:50%", "--json",
                     "--save", str(saved)])
        assert code == 0, capsys.readouterr().err
        epsilon = TrainingResult.load(saved).config["epsilon"]
        assert epsilon == {"kind": "linear", "start": 1.0, "end": 0.01, "episodes": 20}
        return
    result = train("sarsa", "4x4", episodes=40, alpha=table if how == "train-table" else
                   "linear:0.5:0.05:100%")
    assert result.config["alpha"] == {"kind": "linear", "start": 0.5, "end": 0.05,
                                      "episodes": 40}


@pytest.mark.parametrize("value,needle", [
    ({"kind": "linear", "start": 0.5, "end": 0.05, "episodes": "lots"},
     "linear episodes must be an integer >= 1 or a share"),
    ({"kind": "linear", "start": 0.5, "end": 0.05, "episodes": "150%"},
     "linear episodes share must be in (0%, 100%]"),
    ({"kind": "linear", "start": 0.5, "end": 0.05, "episodes": 2.5},
     "linear episodes must be an integer >= 1"),
    ({"kind": "linear", "start": 0.5, "end": 0.05, "episodes": True},
     "linear episodes must be an integer >= 1"),
    ({"kind": "linear", "start": "half", "end": 0.05, "episodes": 10},
     "schedule field 'start' must be a number"),
    ({"kind": 3, "start": 0.5}, "schedule kind must be a string"),
    ({"kind": "cosine", "start": 0.5}, "unknown schedule kind 'cosine'"),
    ({"kind": "linear", "start": 0.5, "end": 0.05}, "a linear schedule needs 'episodes'"),
    ({"kind": "constant", "start": 0.1, "value": 0.2}, "'start' or 'value', not both"),
    ({"kind": "constant", "start": 0.1, "speed": 2}, "unknown schedule field(s) 'speed'"),
    ("linear:0.5:0.05:2.5", "linear episodes must be an integer >= 1"),
    ("linear:0.5:x:10", "cannot read schedule 'linear:0.5:x:10' (end 'x' is not a number)"),
    ("linear:0.5:0.05:10:3", "too many numbers for linear"),
    ("fast", "cannot read schedule 'fast'"),
    ([0.1, 0.2], "expected a number or a schedule, got a list [0.1, 0.2]"),
    ("", "cannot read schedule ''"),
    (True, "expected a number or a schedule, got True"),
])
@pytest.mark.parametrize("key", ["alpha", "epsilon"])
def test_a_bad_schedule_in_python_is_one_line_naming_its_key(key, value, needle):
    with pytest.raises(ValueError) as info:
        train("sarsa", "4x4", episodes=10, **{key: value})
    message = str(info.value)
    assert message.startswith(f"{key}: ") and "\n" not in message, message
    assert needle in message
    assert "invalid literal" not in message and "Traceback" not in message
