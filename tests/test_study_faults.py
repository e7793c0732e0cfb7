"""Faults and bad input for studies: SIGKILL at random moments, Ctrl-C, two runners on one
directory, corrupt and truncated run files, another study's directory, unwritable output, and
the fuzz corpus of study files in ``tests/corpus/studies`` (every file's header says what it must
give: ``# expect: ok`` with ``# runs: N``, or ``# expect: error`` with ``# message: ...``).

Runs are written in batch files (several runs a file); whatever happens, the results after
resuming are bit-identical to an uninterrupted run, each run is held once, no partial file
remains, and every refusal is one line on stderr with nothing written."""

from __future__ import annotations

import contextlib
import json
import math
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import filelock
import psutil
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from frozenlab.cli import main
from frozenlab.study.config import read_study, run_id
from frozenlab.study.runner import run_study
from frozenlab.study.store import CorruptRun, read_run_ids
from helpers import (
    assert_same_runs,
    default_sigint,
    frozenlab_cmd,
    one_line_error,
    snapshot,
    write_study,
)

CORPUS = Path(__file__).parent / "corpus" / "studies"
FAULT_STUDY = """\
name = "faults"
seeds = 3
algorithms = ["mc", "sarsa", "q_learning"]
[[lakes]]
map = "4x4"
episodes = 1500
max_steps = 60
[[lakes]]
map = "10x10"
episodes = 2500
max_steps = 150
[environments]
original = { rewards = "original" }
reshaped = { rewards = "reshaped" }
[hyperparameters.default]
epsilon = { kind = "linear", start = 1.0, end = 0.01, episodes = "50%" }
"""
N_FAULT_RUNS = 2 * 2 * 3 * 3


@pytest.fixture(scope="module")
def fault_study(tmp_path_factory):
    return write_study(tmp_path_factory.mktemp("study"), FAULT_STUDY, "faults.toml")


@pytest.fixture(scope="module")
def reference(fault_study, tmp_path_factory):
    """The fault study run once, uninterrupted, in this process: (directory, run ids)."""
    out = tmp_path_factory.mktemp("reference") / "out"
    study = read_study(fault_study)
    run_study(study, out, workers=2, notice=lambda line: None)
    return out, [run_id(c) for c in study.runs]


def _batches(out: Path) -> list[Path]:
    return sorted((out / "runs").glob("batch-*.parquet")) if (out / "runs").exists() else []


def _held(out: Path) -> list[str]:
    return [rid for p in _batches(out) for rid in read_run_ids(p)]


@pytest.fixture
def assert_same_as_reference(reference):
    """Every run there once, in batch files only, bit-identical to the reference, and no
    partial file left."""
    def check(out: Path) -> None:
        ref, ids = reference
        held = _held(out)
        assert sorted(held) == sorted(ids), "missing, extra or repeated runs"
        assert {p.name for p in (out / "runs").iterdir()} == {p.name for p in _batches(out)}
        leftovers = [p for p in out.rglob("*") if p.name.endswith(".tmp")]
        assert not leftovers, leftovers
        assert_same_runs(out, ref, ids)
    return check


_COUNTS: dict[tuple, int] = {}


def _finished_files(out: Path) -> int:
    """Runs finished in ``out`` (the runs of its batch files; each file read once)."""
    total = 0
    for path in _batches(out):
        try:
            st = path.stat()
        except FileNotFoundError:
            continue
        key = (str(path), st.st_size, st.st_mtime_ns)
        if key not in _COUNTS:
            try:
                _COUNTS[key] = len(read_run_ids(path))
            except (CorruptRun, FileNotFoundError):
                continue
        total += _COUNTS[key]
    return total


# --------------------------------------------------------------------------- kill -9
def _watch(out: Path, proc: subprocess.Popen, target: int, until: float = math.inf) -> list[float]:
    """Poll (every 2 ms) until ``out`` holds ``target`` finished runs, ``proc`` ends or the
    monotonic clock passes ``until``; return the time each new run was first seen (the runs of
    one batch file are seen at once)."""
    seen, stamps = _finished_files(out), []
    deadline = time.monotonic() + 120
    while seen < target and proc.poll() is None and time.monotonic() < until:
        assert time.monotonic() < deadline, "no progress in 120 s"
        time.sleep(0.002)
        now, n = time.monotonic(), _finished_files(out)
        stamps += [now] * max(0, n - seen)
        seen = max(seen, n)
    return stamps


def _startup_seconds(cmd: list[str]) -> float:
    """How long ``cmd`` takes from its start to its first batch file (then it is killed)."""
    out = Path(cmd[cmd.index("--out") + 1])
    t0 = time.monotonic()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        stamps = _watch(out, proc, 1)
        assert stamps, f"the probe run ended with {proc.poll()} before writing a run"
        return stamps[0] - t0
    finally:
        proc.kill()
        proc.wait(30)


@pytest.mark.slow
def test_sigkill_at_random_moments_then_resume(fault_study, reference, tmp_path,
                                               assert_same_as_reference, record_property):
    """Six SIGKILLs: two during start-up, four during the runs (batches being computed and
    written by this process and a worker); then a resume. The moments are random but scaled to
    what is measured here (the start-up time, the time between batch files), so that on a fast
    machine as on a slow one the study does not finish before the kills."""
    out = tmp_path / "out"
    rng = random.Random(int(os.environ.get("FROZENLAB_FAULT_SEED", "20240605")))
    cmd = frozenlab_cmd("run", str(fault_study), "--out", str(out), "--workers", "2", "--quiet")
    # start-up (imports, study files, lock, scan, warm-up, spawning workers) as measured on a
    # fresh directory, then the shortest seen from each resume below
    startups = [_startup_seconds(frozenlab_cmd("run", str(fault_study), "--out",
                                               str(tmp_path / "probe"), "--workers", "2",
                                               "--quiet"))]
    gaps: list[float] = []  # mean seconds between new run files, per attempt
    kills, mid_study, tmp_seen, finished_early, startup_cut = 0, 0, 0, False, 0
    for attempt in range(6):
        before = _finished_files(out)
        t0 = time.monotonic()
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        if attempt in (0, 3):  # during start-up: at a random moment of it, at the latest its end
            moment = t0 + rng.uniform(0.05, 0.9) * min(startups)
            startup_cut += bool(_watch(out, proc, before + 1, until=moment))
        else:  # during the runs: after a random number of new files, at a random instant
            target = max(before + 1, min(before + rng.randint(2, 6), N_FAULT_RUNS - 4))
            stamps = _watch(out, proc, target)
            if stamps:
                startups.append(stamps[0] - t0)
            if len(stamps) >= 2:
                gaps.append((stamps[-1] - stamps[0]) / (len(stamps) - 1))
            time.sleep(rng.uniform(0.0, 1.0) * (min(gaps) if gaps else 0.01))
        if proc.poll() is not None:  # it finished before the kill
            assert proc.returncode == 0
            finished_early = True
            break
        proc.send_signal(signal.SIGKILL)
        proc.wait(30)
        kills += 1
        after = _finished_files(out)
        mid_study += before < after < N_FAULT_RUNS
        tmp_seen += len(list(out.rglob("*.tmp")))
    final = subprocess.run(cmd[:-1] + ["--json"], capture_output=True, text=True, timeout=120)
    assert final.returncode == 0, final.stderr
    assert_same_as_reference(out)
    record_property("sigkill_faults_injected", kills)
    record_property("sigkill_mid_study", mid_study)
    record_property("sigkill_startup_seconds", round(min(startups), 3))
    record_property("sigkill_startup_kills_at_first_file", startup_cut)
    record_property("tmp_files_left_by_kills", tmp_seen)
    assert kills >= 4 and mid_study >= 2, (kills, mid_study, finished_early, startups, gaps)


# --------------------------------------------------------------------------- Ctrl-C
@pytest.mark.slow
def test_ctrl_c_keeps_finished_runs_and_exits_130(fault_study, tmp_path, assert_same_as_reference):
    out = tmp_path / "out"
    cmd = frozenlab_cmd("run", str(fault_study), "--out", str(out), "--workers", "2", "--quiet")
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=default_sigint)
    deadline = time.monotonic() + 60
    while not _finished_files(out):
        assert time.monotonic() < deadline and proc.poll() is None
        time.sleep(0.01)
    at_signal = _finished_files(out)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    if proc.returncode == 0:
        pytest.skip("the study finished before Ctrl-C arrived")
    assert proc.returncode == 130, stderr
    # the batches the worker had started are waited for and kept, said in one notice
    waited = stderr.startswith("frozenlab run: stopping: waiting for the ")
    line = one_line_error(stderr.split("\n", 1)[1] if waited else stderr)
    assert re.search(r"interrupted: \d+ of 36 runs finished and kept", line), line
    kept = _finished_files(out)
    assert 0 < kept < N_FAULT_RUNS and kept >= at_signal
    if waited:
        assert kept > at_signal and f"{kept} of 36 runs finished and kept" in line
    again = subprocess.run(cmd + ["--json"], capture_output=True, text=True, timeout=120)
    assert again.returncode == 0, again.stderr
    assert json.loads(again.stdout)["skipped"] == kept
    assert_same_as_reference(out)


def test_a_ctrl_c_while_a_batch_is_written_comes_after_it_is_counted():
    """The runner writes a batch's file and counts its runs as one step: a Ctrl-C in the
    middle (here sent by the write itself) is raised once both are done, so the message's
    "N runs kept" is what is on disk (it said 6 with 9 on disk when the Ctrl-C fell between
    the write and the count)."""
    from frozenlab.progress import Progress
    from frozenlab.study import runner

    class Store:
        def __init__(self):
            self.written: list[list[dict]] = []

        def write(self, records):
            signal.raise_signal(signal.SIGINT)  # Python runs the handler here, at once
            self.written.append(records)

    report = runner.RunReport(out="out", study="s", backend="local", workers=1, runs=3,
                              skipped=0, computed=0, recomputed=0, steps=0, seconds=0.0)
    records = [{"summary": {"steps": 5}}, {"summary": {"steps": 7}}]
    store = Store()
    before = signal.signal(signal.SIGINT, signal.default_int_handler)  # Ctrl-C raises
    try:
        with pytest.raises(KeyboardInterrupt):
            runner._done(report, Progress("run", 3, "runs", mode="off"), store, records)
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        signal.signal(signal.SIGINT, before)
    assert store.written == [records]
    assert (report.computed, report.steps, report.batches) == (2, 12, 1)


LONG_STUDY = """
name = "long"
seeds = 2
algorithms = ["mc"]
[[lakes]]
map = "10x10"
episodes = 1000000
"""


def _fork_servers(proc: subprocess.Popen) -> list[psutil.Process]:
    """``proc``'s children whose command line is the fork server's (its pool workers are
    the server's children)."""
    return [child for child in psutil.Process(proc.pid).children()
            if "multiprocessing.forkserver" in " ".join(child.cmdline())]


def _busy_worker(proc: subprocess.Popen, cpu_seconds: float = 0.5,
                 timeout: float = 240) -> None:
    """Wait until one of ``proc``'s pool workers has computed for ``cpu_seconds``: a worker
    that has used that much processor time is in a batch of runs, not starting."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()[1]
        with contextlib.suppress(psutil.Error):
            for server in _fork_servers(proc):
                for worker in server.children():
                    times = worker.cpu_times()
                    if times.user + times.system >= cpu_seconds:
                        return
        time.sleep(0.05)
    raise AssertionError(f"no worker computed for {cpu_seconds} s within {timeout} s")


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the fork server's workers")
@pytest.mark.parametrize("twice", [False, True])
def test_ctrl_c_waits_for_the_workers_batches_and_a_second_drops_them(tmp_path, twice):
    """Two Monte Carlo runs of seconds each, in two batches the pool's one worker holds (the
    runner keeps two a worker ahead): a Ctrl-C to the process group (as a terminal sends it),
    once the worker computes, says it waits for the batches the worker started and keeps them;
    a second Ctrl-C, sent once that notice is out, ends the worker at once and drops them.
    Either way one error line after the notice, status 130, and a rerun resumes."""
    path = write_study(tmp_path, LONG_STUDY)
    out = tmp_path / "out"
    cmd = frozenlab_cmd("run", str(path), "--out", str(out), "--workers", "2", "--quiet")
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, preexec_fn=default_sigint)
    _busy_worker(proc)
    os.killpg(proc.pid, signal.SIGINT)
    assert proc.stderr is not None
    notice = proc.stderr.readline()
    assert notice.startswith("frozenlab run: stopping: waiting for the ") and \
        notice.endswith("of runs the workers have started, to keep them (Ctrl-C again to drop "
                        "them)\n"), notice + proc.communicate()[1]
    if twice:
        os.killpg(proc.pid, signal.SIGINT)
        started = time.monotonic()
    stdout, error = proc.communicate(timeout=300)
    assert proc.returncode == 130, error
    kept = _finished_files(out)
    assert f"interrupted: {kept} of 2 runs finished and kept" in one_line_error(error)
    if twice:
        assert time.monotonic() - started < 10  # not the seconds a run takes
    else:
        assert kept >= 1  # the worker's batch, finished during the wait
    again = subprocess.run(cmd + ["--json"], capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert json.loads(again.stdout)["skipped"] == kept


def _forking(proc: subprocess.Popen, timeout: float = 60) -> None:
    """Wait until ``proc`` has asked its fork server for a worker (the server, still
    importing its preload, forks none yet): ``proc`` has a fork server."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()[1]
        with contextlib.suppress(psutil.Error):
            if _fork_servers(proc):
                return
        time.sleep(0.01)
    raise AssertionError(f"no fork server within {timeout} s")


SLOW_PRELOAD = "import time\ntime.sleep(2)\n"


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the fork server")
@pytest.mark.parametrize("twice", [False, True])
def test_ctrl_c_while_the_workers_start_prints_one_line(tmp_path, twice):
    """Ctrl-C while the fork server still imports what the workers need (held here at two
    seconds by a module of the preload), once or twice: one line, status 130, and no
    traceback from a worker left to start after the runner had gone (it found the pool's
    semaphores unlinked: seen with a second Ctrl-C half a second after the first)."""
    (tmp_path / "slow_preload.py").write_text(SLOW_PRELOAD)
    script = tmp_path / "run.py"
    script.write_text(textwrap.dedent(f"""
        import sys
        import frozenlab.study.compute as compute
        from frozenlab.cli import main

        if __name__ == "__main__":
            compute.PRELOAD = (*compute.PRELOAD, "slow_preload")
            import frozenlab.study.runner as runner
            runner.PRELOAD = compute.PRELOAD
            sys.exit(main(["run", {str(write_study(tmp_path, FAULT_STUDY))!r}, "--out",
                           {str(tmp_path / "out")!r}, "--workers", "2", "--quiet"]))
    """))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path),
                                                        os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=default_sigint, env=env, cwd=tmp_path)
    _forking(proc)
    time.sleep(0.3)  # the fork server importing, the runner waiting for its worker
    os.killpg(proc.pid, signal.SIGINT)
    if twice:
        time.sleep(0.5)
        os.killpg(proc.pid, signal.SIGINT)
    _, error = proc.communicate(timeout=120)
    assert proc.returncode == 130, error
    assert re.search(r"interrupted: \d+ of 36 runs finished and kept", one_line_error(error))


# --------------------------------------------------------------------------- two runners
@pytest.mark.slow
def test_second_concurrent_run_is_refused(fault_study, tmp_path, capsys, assert_same_as_reference):
    out = tmp_path / "out"
    first = subprocess.Popen(frozenlab_cmd("run", str(fault_study), "--out", str(out),
                                           "--workers", "2", "--quiet"),
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not (out / "study.json").exists():  # written under the lock
        assert time.monotonic() < deadline and first.poll() is None
        time.sleep(0.01)
    code = main(["run", str(fault_study), "--out", str(out), "--workers", "1"])
    still_running = first.poll() is None
    err = capsys.readouterr().err
    _, first_err = first.communicate(timeout=120)
    assert first.returncode == 0, first_err
    assert still_running, "the first run ended before the second tried"
    assert code == 1
    assert "is in use by another frozenlab run" in one_line_error(err)
    assert_same_as_reference(out)


def test_held_lock_refuses_and_changes_nothing(fault_study, reference, tmp_path, capsys):
    out = tmp_path / "out"
    shutil.copytree(reference[0], out)
    before = snapshot(out)
    with filelock.FileLock(str(out / ".lock"), timeout=0):  # another runner's lock
        assert main(["run", str(fault_study), "--out", str(out)]) == 1
    assert "in use by another frozenlab run" in one_line_error(capsys.readouterr().err)
    assert snapshot(out) == before


# --------------------------------------------------------------------------- damaged files
def _flip(path: Path, offset: int, n: int = 8) -> None:
    data = bytearray(path.read_bytes())
    for i in range(offset, offset + n):
        data[i] ^= 0xFF
    path.write_bytes(bytes(data))


def _silently_changed(path: Path) -> None:
    """Rewrite a batch file as valid Parquet with one Q value of its first run changed (damage
    that no Parquet check sees: only the run's checksum does)."""
    table = pq.read_table(path)
    meta = pq.read_schema(path).metadata
    q = table.column("q").to_pylist()
    q[0][0] += 1e-9
    table = table.set_column(table.schema.get_field_index("q"), "q",
                             pa.array(q, table.schema.field("q").type))
    pq.write_table(table.replace_schema_metadata(meta), path)


def test_damaged_batch_files_are_recomputed(fault_study, reference, tmp_path, capsys,
                                            assert_same_as_reference):
    out = tmp_path / "out"
    shutil.copytree(reference[0], out)
    files = _batches(out)
    assert len(files) >= 6
    damaged = files[0], files[1], files[2], files[3], files[4], files[5]
    ids = {p.name: read_run_ids(p) for p in damaged}
    p = damaged
    p[0].write_bytes(p[0].read_bytes()[: p[0].stat().st_size // 2])        # truncated
    chunk = pq.ParquetFile(p[1]).metadata.row_group(0).column(4)           # 'q' data
    _flip(p[1], chunk.data_page_offset + chunk.total_compressed_size // 2)  # flipped bytes
    p[2].write_bytes(os.urandom(2000))                                      # garbage
    p[3].write_bytes(b"")                                                   # empty
    _silently_changed(p[4])                                                 # one Q value
    col = pq.ParquetFile(p[5]).metadata.row_group(0).column(
        pq.read_schema(p[5]).get_field_index("checksum"))
    _flip(p[5], col.data_page_offset + col.total_compressed_size - 4, 2)    # checksum bytes
    (out / "runs" / ".batch-0123456789abcdef.999.tmp").write_bytes(b"half a file")  # a kill's
    untouched = {k: v for k, v in snapshot(out).items()
                 if not any(f.name in k for f in damaged) and not k.endswith(".tmp")
                 and not k.startswith("study.")}
    assert main(["run", str(fault_study), "--out", str(out), "--workers", "1", "--quiet"]) == 0
    err = capsys.readouterr().err.splitlines()
    assert len(err) == len(damaged), err
    for line, path in zip(err, damaged, strict=True):
        assert line.startswith("recomputing ") and f"runs/{path.name}: file was damaged" in line
    # the unreadable ones cannot say how many runs they held; the readable ones do
    assert "the runs of" in err[0] and "the runs of" in err[2] and "the runs of" in err[3]
    assert f"{len(ids[p[4].name])} run" in err[4] and "checksum mismatch" in err[4]
    assert_same_as_reference(out)
    now = snapshot(out)
    assert all(now[k] == v for k, v in untouched.items())  # the good files were not rewritten


# --------------------------------------------------------------------------- refused directories
def test_directory_of_another_study_is_refused(fault_study, reference, tmp_path, capsys):
    out = tmp_path / "out"
    shutil.copytree(reference[0], out)
    before = snapshot(out)
    other = tmp_path / "other.toml"
    other.write_text(FAULT_STUDY.replace("[hyperparameters.default]",
                                         "[hyperparameters.default]\ngamma = 0.9"))
    assert main(["run", str(other), "--out", str(out)]) == 1
    line = one_line_error(capsys.readouterr().err)
    assert "holds results of a different study" in line and "'faults'" in line
    assert snapshot(out) == before
    renamed = tmp_path / "renamed.toml"  # the name is part of the study
    renamed.write_text(FAULT_STUDY.replace('name = "faults"', 'name = "faults2"'))
    assert main(["run", str(renamed), "--out", str(out)]) == 1
    assert "different study" in one_line_error(capsys.readouterr().err)
    assert snapshot(out) == before


def test_directory_of_an_older_frozenlab_is_refused(fault_study, reference, tmp_path, capsys):
    """A directory written by the one-file-per-run store (study.json format 1) is refused by
    run and by report, with nothing written."""
    out = tmp_path / "out"
    shutil.copytree(reference[0], out)
    study_json = out / "study.json"
    study_json.write_text(study_json.read_text().replace('"frozenlab.study/2"',
                                                         '"frozenlab.study/1"'))
    before = snapshot(out)
    assert main(["run", str(fault_study), "--out", str(out)]) == 1
    assert "written by an older frozenlab" in one_line_error(capsys.readouterr().err)
    assert main(["report", str(out)]) != 0
    assert "written by an older frozenlab" in one_line_error(capsys.readouterr().err)
    assert snapshot(out) == before


def test_non_study_directory_is_refused(fault_study, tmp_path, capsys):
    out = tmp_path / "home"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    before = snapshot(out)
    assert main(["run", str(fault_study), "--out", str(out)]) == 1
    assert "holds no frozenlab study" in one_line_error(capsys.readouterr().err)
    assert snapshot(out) == before and sorted(os.listdir(out)) == ["notes.txt"]


@pytest.mark.parametrize("where", ["under_a_file", "is_a_file", "proc", "read_only"])
def test_unwritable_output_directory(where, fault_study, tmp_path, capsys):
    if where == "under_a_file":
        (tmp_path / "file").write_text("x")
        out = tmp_path / "file" / "out"
    elif where == "is_a_file":
        out = tmp_path / "file"
        out.write_text("x")
    elif where == "proc":
        out = Path("/proc/frozenlab-test-out")
    else:
        if os.geteuid() == 0:
            pytest.skip("root can write anywhere")
        (tmp_path / "ro").mkdir(mode=0o500)
        out = tmp_path / "ro" / "out"
    assert main(["run", str(fault_study), "--out", str(out)]) == 1
    line = one_line_error(capsys.readouterr().err)
    assert "output directory" in line
    assert not (out.exists() and out.is_dir())


# --------------------------------------------------------------------------- the fuzz corpus
def _corpus():
    files = sorted(CORPUS.glob("*.toml"))
    return [pytest.param(f, id=f"{i + 1:02d}of{len(files)}-{f.stem}") for i, f in enumerate(files)]


def _header(path: Path) -> dict:
    head = path.read_bytes().decode("utf-8", "replace")
    out = dict(re.findall(r"^# (expect|runs|message): (.*)$", head, re.M))
    assert out.get("expect") in ("ok", "error"), f"{path.name}: no '# expect:' header"
    return out


def test_corpus_is_large_enough(record_property):
    files = list(CORPUS.glob("*.toml"))
    kinds = [_header(f)["expect"] for f in files]
    record_property("corpus_inputs", len(files))
    record_property("corpus_valid", kinds.count("ok"))
    record_property("corpus_invalid", kinds.count("error"))
    assert len(files) >= 40 and kinds.count("ok") >= 5


@pytest.mark.parametrize("path", _corpus())
def test_corpus_input(path, tmp_path, capsys):
    expect = _header(path)
    out = tmp_path / "out"
    code = main(["run", str(path), "--out", str(out), "--workers", "1", "--json"])
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err + captured.out
    if expect["expect"] == "ok":
        assert code == 0, captured.err
        result = json.loads(captured.out)
        assert result["runs"] == result["computed"] == int(expect["runs"])
        assert len(_held(out)) == int(expect["runs"])
        return
    assert code != 0
    line = one_line_error(captured.err)
    assert expect["message"] in line, line
    assert captured.out == ""
    assert not out.exists(), "a refused study wrote to the output directory"


BAD_ARGS = [
    (["run", "{study}", "--out", "{out}", "--workers", "0"], "--workers 0"),
    (["run", "{study}", "--out", "{out}", "--workers", "two"], "--workers"),
    (["run", "{study}", "--out", "{out}", "--backend", "spark"], "--backend 'spark'"),
    (["run", "{study}", "--out", "{out}", "--address", "ray://x:1"], "--address: only with"),
    (["run", "{study}", "--out", "{out}", "--backend", "ray", "--address", "127.0.0.1:1"],
     "cannot reach Ray at '127.0.0.1:1'"),
    (["run", "{study}", "--out", "{out}", "--seeds", "0"], "--seeds 0"),
    (["run", "{study}", "--out", "{out}", "--seeds", "-3"], "--seeds -3"),
    (["run", "{study}"], "--out"),
    (["run", "--out", "{out}"], "Missing argument 'study'"),
    (["run", "{missing}", "--out", "{out}"], "no such file"),
    (["run", "{dir}", "--out", "{out}"], "is a directory"),
    (["run", "{study}", "--out", "{out}", "--colour"], "--colour"),
    (["reproduce", "--out", "{out}", "--seeds", "0"], "--seeds 0"),
    (["reproduce", "--out", "{out}", "--backend", "dask"], "--backend 'dask'"),
    (["reproduce", "--out", "{out}", "--workers", "-1"], "--workers -1"),
    (["reproduce", "--out", "{out}", "--study", "mine"],
     "--study 'mine': expected one of report, common, calibration, lakes"),
    (["run", "calibrate", "--out", "{out}"], "no such file"),  # not a built-in name
]


@pytest.mark.parametrize("argv, message", [
    pytest.param(a, m, id=f"{i + 1:02d}of{len(BAD_ARGS)}-{'_'.join(a[2:4] or a[:1])}")
    for i, (a, m) in enumerate(BAD_ARGS)])
def test_bad_command_line(argv, message, tmp_path, capsys):
    study = CORPUS / "ok_minimal.toml"
    out = tmp_path / "out"
    fill = {"{study}": str(study), "{out}": str(out), "{missing}": str(tmp_path / "no.toml"),
            "{dir}": str(tmp_path)}
    code = main([fill.get(a, a) for a in argv])
    captured = capsys.readouterr()
    assert code != 0
    assert message in one_line_error(captured.err)
    assert not out.exists()
