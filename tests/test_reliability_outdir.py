"""Output directories (docs/design.md §9): a new experiment refuses a non-empty ``--out``
unless ``--overwrite`` replaces it as a whole; a full disk or a file size limit leaves no
temporary file and a clear error naming the file; a failed write leaves the old file."""

import errno
import subprocess
import sys

import pytest
from cli_helpers import ibsr

from ibsr import atomic
from ibsr.atomic import atomic_write

QUICK = ("reproduce", "--quick", "--task", "gridworld", "--learners", "q-sr", "--no-figures")


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    out = tmp_path_factory.mktemp("finished") / "run"
    r = ibsr(*QUICK, "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert (out / "summary.json").is_file() and not (out / "INCOMPLETE").exists()
    return out


def test_a_non_empty_directory_without_a_store_is_refused(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    r = ibsr(*QUICK, "--out", str(tmp_path))
    assert r.returncode == 2
    assert "--overwrite" in r.stderr and "not empty" in r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]


def test_a_directory_with_a_store_is_refused_naming_resume_and_overwrite(finished):
    before = {p.name: p.read_bytes() for p in finished.iterdir() if p.is_file()}
    r = ibsr(*QUICK, "--out", str(finished))
    assert r.returncode == 2
    assert "--resume" in r.stderr and "--overwrite" in r.stderr
    assert {p.name: p.read_bytes() for p in finished.iterdir() if p.is_file()} == before


def test_overwrite_replaces_the_contents_as_a_whole(tmp_path, finished):
    out = tmp_path / "run"
    out.mkdir()
    (out / "summary.json").write_text('{"stale": true}')
    (out / "stray.csv").write_text("old")
    r = ibsr(*QUICK, "--out", str(out), "--overwrite")
    assert r.returncode == 0, r.stderr
    assert not (out / "stray.csv").exists()
    assert (out / "summary.json").read_text() != '{"stale": true}'
    assert (out / "curves.csv").read_bytes() == (finished / "curves.csv").read_bytes()
    assert not list(tmp_path.glob(".run.replaced-*")), "the old contents were not removed"


def test_an_out_path_that_is_a_file_is_refused(tmp_path):
    target = tmp_path / "file"
    target.write_text("x")
    r = ibsr(*QUICK, "--out", str(target))
    assert r.returncode == 2 and "not a directory" in r.stderr
    assert target.read_text() == "x"


def _under_file_size_limit(limit, *args):
    """The command line of ``python -m ibsr *args`` under a file size limit. A small Python
    sets the limit on itself and then execs the command (the limit and the ignored SIGXFSZ
    carry over): unlike ``preexec_fn``, safe while this process has threads."""
    setup = (
        "import os, resource, signal, sys\n"
        # A write past the limit then fails with EFBIG instead of killing the process.
        "signal.signal(signal.SIGXFSZ, signal.SIG_IGN)\n"
        f"resource.setrlimit(resource.RLIMIT_FSIZE, ({limit}, {limit}))\n"
        "os.execv(sys.executable, [sys.executable, '-m', 'ibsr', *sys.argv[1:]])\n"
    )
    return [sys.executable, "-c", setup, *args]


def test_a_file_size_limit_gives_a_clear_error_and_no_temporary_file(finished, tmp_path):
    # A copy of the finished run whose files `ibsr report` rewrites under a 40 kB limit
    # (above the store's 32 KiB WAL index): the store is only read, and curves.csv (larger
    # than that) cannot be written.
    out = tmp_path / "run"
    subprocess.run(["cp", "-r", str(finished), str(out)], check=True)
    assert (out / "curves.csv").stat().st_size > 40_000
    old_curves = (out / "curves.csv").read_bytes()
    r = subprocess.run(
        _under_file_size_limit(40_000, "report", str(out), "--no-figures"),
        capture_output=True,
        text=True,
        check=False,
        timeout=300,
    )
    assert r.returncode == 2, r.stderr
    assert "cannot write" in r.stderr and "curves.csv" in r.stderr
    assert "Traceback" not in r.stderr
    assert not [p.name for p in out.iterdir() if p.name.endswith(".tmp")]
    assert (out / "curves.csv").read_bytes() == old_curves  # the old file, whole
    assert (out / "INCOMPLETE").is_file() and not (out / "summary.json").exists()
    # Without the limit, the same command completes the directory again.
    r = ibsr("report", str(out), "--no-figures")
    assert r.returncode == 0, r.stderr
    assert (out / "summary.json").is_file() and not (out / "INCOMPLETE").exists()


class _FullDisk:
    """A file object whose writes fail as on a full disk, after ``room`` bytes."""

    def __init__(self, f, room):
        self._f, self._room = f, room

    def write(self, data):
        if len(data) > self._room:
            raise OSError(errno.ENOSPC, "No space left on device")
        self._room -= len(data)
        return self._f.write(data)

    def __getattr__(self, name):
        return getattr(self._f, name)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return self._f.__exit__(*exc)


def test_a_full_disk_leaves_the_old_file_and_no_temporary_one(tmp_path, monkeypatch):
    target = tmp_path / "table.md"
    target.write_text("old table")
    real_open = open

    def full_disk_open(*args, **kwargs):
        return _FullDisk(real_open(*args, **kwargs), room=10)

    monkeypatch.setattr(atomic, "open", full_disk_open, raising=False)
    with pytest.raises(OSError, match=r"cannot write .*table\.md: No space left") as info:
        with atomic_write(target) as f:
            f.write("a new table, longer than the room left")
    assert info.value.errno == errno.ENOSPC
    assert target.read_text() == "old table"
    assert [p.name for p in tmp_path.iterdir()] == ["table.md"]
