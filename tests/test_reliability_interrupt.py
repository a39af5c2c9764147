"""Ctrl-C on a real ``ibsr reproduce`` (docs/design.md §9): SIGINT sent to the subprocess
before its first run has finished, in the middle of its runs, and while it writes its files.
Each time it prints "interrupted" and exits 130 soon after the signal; the output directory
is marked ``INCOMPLETE`` with no ``summary.json`` (never a mix that looks finished); every
run committed before the signal is still in the store; ``--resume`` completes it into the
same results as an uninterrupted run. The latencies are printed (``pytest -s``), and only
loosely bounded: the machine may be busy."""

import re
import signal
import sqlite3
import subprocess
import sys
import threading
import time

import pytest
from cli_helpers import ibsr
from store_helpers import table_without_timing

# 2 learners x 4 runs of the wheels task, one run per chunk on one thread: about 1 s a run.
ARGS = (
    "reproduce",
    "--task", "wheels",
    "--scenes", "maze4x4",
    "--learners", "q-sr", "tosl-ibsr",
    "--runs", "4",
    "--threads", "1",
    "--chunk-runs", "1",
    "--bootstrap", "200",
    "--no-figures",
)  # fmt: skip
TOTAL_UNITS = 8


def _units(out):
    store = out / "runs.sqlite"
    if not store.exists():
        return None
    try:
        with sqlite3.connect(f"file:{store}?mode=ro", uri=True, timeout=0.1) as db:
            return db.execute("SELECT COUNT(*) FROM units").fetchone()[0]
    except sqlite3.Error:
        return None  # still being created


def _interrupt_when(out, ready, *, timeout=600):
    """Start ``ibsr reproduce --out out``, send SIGINT once ``ready(out)`` holds, and return
    (exit code, stderr, seconds from the signal to the exit, units stored at the signal)."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "ibsr", *ARGS, "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + timeout
    while not ready(out):
        if proc.poll() is not None:
            break
        assert time.monotonic() < deadline, "the condition never held"
        time.sleep(0.005)
    units_at_signal = _units(out) or 0
    sent = time.monotonic()
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=timeout)
    return proc.returncode, err, time.monotonic() - sent, units_at_signal


def _assert_interrupted_state(out, code, err, units_at_signal):
    assert code == 130, err
    assert "interrupted" in err
    assert "Traceback" not in err and "PanicException" not in err, err
    assert (out / "INCOMPLETE").is_file()
    assert not (out / "summary.json").exists()
    assert not list(out.glob(".*.tmp")), "a temporary file was left behind"
    assert (_units(out) or 0) >= units_at_signal  # nothing committed was lost


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An uninterrupted run of the same experiment."""
    out = tmp_path_factory.mktemp("reference") / "run"
    result = ibsr(*ARGS, "--out", str(out))
    assert result.returncode == 0, result.stderr
    return out


def _resume_matches(out, reference):
    result = ibsr(*ARGS, "--resume", str(out))
    assert result.returncode == 0, result.stderr
    assert (out / "summary.json").is_file() and not (out / "INCOMPLETE").exists()
    for name in ("curves.csv", "episodes.csv"):
        assert (out / name).read_bytes() == (reference / name).read_bytes(), name
    assert table_without_timing(out / "table.md") == table_without_timing(reference / "table.md")


def test_sigint_before_the_first_run_finishes(tmp_path, reference):
    out = tmp_path / "run"
    code, err, latency, at_signal = _interrupt_when(out, lambda o: _units(o) == 0)
    print(f"\nSIGINT before the first run finished: exit {code} after {latency:.2f} s")
    _assert_interrupted_state(out, code, err, at_signal)
    assert latency < 20
    _resume_matches(out, reference)


def test_sigint_in_the_middle_of_the_runs(tmp_path, reference):
    out = tmp_path / "run"
    code, err, latency, at_signal = _interrupt_when(out, lambda o: (_units(o) or 0) >= 3)
    print(f"\nSIGINT after {at_signal} of {TOTAL_UNITS} runs: exit {code} after {latency:.2f} s")
    _assert_interrupted_state(out, code, err, at_signal)
    assert at_signal <= (_units(out) or 0) < TOTAL_UNITS
    assert latency < 20
    _resume_matches(out, reference)


def test_sigint_while_the_files_are_written(tmp_path, reference):
    out = tmp_path / "run"
    code, err, latency, at_signal = _interrupt_when(out, lambda o: (_units(o) or 0) == TOTAL_UNITS)
    print(f"\nSIGINT after the last run: exit {code} after {latency:.2f} s")
    # The directory, not the exit code, says what happened: the signal may arrive after the
    # last file, while the store closes or the interpreter shuts down (exit 130 or -2).
    assert "Traceback" not in err and "PanicException" not in err, err
    assert not list(out.glob(".*.tmp")), "a temporary file was left behind"
    if not (out / "INCOMPLETE").exists():
        # The files were all written before the signal took effect: a finished directory.
        assert (out / "summary.json").is_file()
        assert code in (0, 130, -signal.SIGINT), err
    else:
        # Interrupted: INCOMPLETE decides, even if summary.json (written last, just before
        # INCOMPLETE is removed) is already there.
        assert code == 130 and "interrupted" in err, err
        assert (_units(out) or 0) >= at_signal
        _resume_matches(out, reference)


# The same study in chunks of 4 runs (one condition's runs in one native call).
CHUNKED = tuple(
    "4" if a == "1" and ARGS[i - 1] == "--chunk-runs" else a for i, a in enumerate(ARGS)
)
_REPORTED = re.compile(r"\b(\d+)/" + str(TOTAL_UNITS) + r"\b")


def _reported(lines):
    """The largest count of finished runs the progress bar printed."""
    counts = [int(m.group(1)) for line in lines for m in _REPORTED.finditer(line)]
    return max(counts, default=0)


def test_sigint_inside_a_chunk_keeps_the_runs_it_finished(tmp_path, reference):
    """Regression: on Ctrl-C the runs that had finished inside the chunk being run were
    thrown away (only whole chunks reached the store), though the bar had counted them."""
    assert CHUNKED != ARGS and "4" in CHUNKED
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-m", "ibsr", *CHUNKED, "--out", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    lines = []
    reader = threading.Thread(target=lambda: lines.extend(proc.stderr), daemon=True)
    reader.start()
    deadline = time.monotonic() + 600
    # Two runs of the first chunk of four reported, the chunk itself not yet stored.
    while _reported(list(lines)) < 2:
        assert proc.poll() is None, "".join(lines)
        assert time.monotonic() < deadline, "no run was reported"
        time.sleep(0.005)
    at_signal = _units(out) or 0
    proc.send_signal(signal.SIGINT)
    code = proc.wait(timeout=600)
    reader.join(timeout=10)
    err = "".join(lines)
    _assert_interrupted_state(out, code, err, at_signal)
    reported = _reported(lines)
    print(f"\nSIGINT inside a chunk: {reported} runs reported, {_units(out)} stored")
    assert at_signal == 0, "the first chunk was complete before the signal: not the case"
    assert reported >= 2
    assert (_units(out) or 0) >= reported, err
    # Resumed with chunks of one run, the store and files equal the uninterrupted run's
    # (a run's seeds depend on the study's seed, its condition and its index only).
    _resume_matches(out, reference)
    _assert_same_results(out, reference)


def _assert_same_results(out, reference):
    from ibsr.experiment.store import RunStore

    with RunStore.open(out) as a, RunStore.open(reference) as b:
        assert a.results() == b.results()
