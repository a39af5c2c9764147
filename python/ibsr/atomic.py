"""Writing a file atomically: a reader sees the old file or the whole new one, never a part.

Every file the ``ibsr`` command line writes (JSON, CSV, Markdown, PNG figures) goes through
:func:`atomic_write`, so an interrupted or failed run never leaves a truncated result behind
(docs/design.md §9: files are written atomically).
"""

from __future__ import annotations

import os
import secrets
import stat
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

__all__ = ["atomic_write", "fsync_directory"]


@contextmanager
def atomic_write(path: str | os.PathLike[str], *, binary: bool = False) -> Iterator[IO[Any]]:
    """Open a new file next to ``path`` for writing; when the block ends, it replaces ``path``.

    The data goes to a uniquely named temporary file in the target directory (so the final
    rename stays within one file system and two writers never share a file), which is
    flushed and ``fsync``-ed before ``os.replace`` puts it in place; the directory is then
    ``fsync``-ed too, so that the rename survives a crash. If the block raises,
    the temporary file is removed and ``path`` is left as it was; an ``OSError`` of the
    write itself (a full disk, a file size limit) is re-raised naming ``path``, with its
    ``errno``. Text is UTF-8 and written
    as given (``newline=""``: no line-ending translation, as the ``csv`` module requires).
    Missing parent directories are created. A new file gets ``0o666`` less the umask, as
    with ``open``; a replaced file keeps its permission bits.

    >>> import pathlib, tempfile
    >>> target = pathlib.Path(tempfile.mkdtemp()) / "note.txt"
    >>> with atomic_write(target) as f:
    ...     _ = f.write("hello\\n")
    >>> target.read_text()
    'hello\\n'
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.with_name(f".{target.name}.{secrets.token_hex(8)}.tmp")
    # open(..., "x") rather than tempfile.mkstemp: mkstemp creates the file 0o600, which
    # os.replace would carry over to the result; open() creates it 0o666 less the umask, as
    # any file the user writes. "x": never write into a file that already exists.
    # Opened before the try: if even that fails, there is no file of ours to remove.
    f = open(tmp, "xb") if binary else open(tmp, "x", encoding="utf-8", newline="")
    try:
        try:
            with f:
                _keep_mode(target, tmp)
                yield f
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, target)
        except OSError as e:
            # A full disk (ENOSPC), a file size limit (EFBIG)...: name the file meant, not
            # the temporary one (which is removed below), and keep the errno.
            if e.filename is not None and e.filename != str(tmp):
                raise
            raise OSError(e.errno, f"cannot write {target}: {e.strerror or e}") from e
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    fsync_directory(target.parent)


def _keep_mode(target: Path, tmp: Path) -> None:
    """Gives ``tmp`` the permission bits of the file it will replace, if there is one: a
    rewrite must not widen a file its owner made private (``chmod 600``)."""
    try:
        mode = stat.S_IMODE(os.stat(target).st_mode)
    except FileNotFoundError:
        return
    os.chmod(tmp, mode)


def fsync_directory(directory: Path) -> None:
    """Makes a rename inside ``directory`` durable: until the directory itself is synced, a
    crash can bring back the old entry (or none) although the new file's data is on disk.
    Windows cannot open a directory as a file and needs no such step."""
    if os.name == "nt":
        return
    fd = os.open(directory, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
