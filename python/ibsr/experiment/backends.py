"""Where an experiment's chunks of units run: in this process, or on a Ray cluster.

Every backend takes the chunks still to run and yields ``(chunk, rows)`` as chunks finish,
in whatever order they finish; the driver (:mod:`ibsr.experiment.study`) commits each to the
run store before the backend counts it as finished on the progress bar. A run that fails
with an error of its own stops the study with a :class:`~ibsr.experiment.units.UnitError`
naming its chunk, after the chunks already running have finished and been yielded.

``local`` runs ``threads`` chunks at a time on a thread pool of this process, each chunk one
call of the native core on one thread (the GIL is released inside), so finished units reach
the store while the study goes on; each run counts on the progress bar as it finishes. On Ctrl-C the
chunks in flight are cancelled (:class:`ibsr.CancelToken`): they stop within a simulated
step, and the runs they had finished are handed to the driver's ``keep`` (which stores
them), so every run the bar counted is in the store and a resume runs only the others.
``ray`` (:mod:`ibsr.experiment.ray_backend`) runs each chunk as a Ray task; a cancelled
Ray task's finished runs are lost (its worker is killed), and its bar counts whole chunks.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from typing import Any, TypeVar
from typing import Protocol as TypingProtocol

from ibsr import _core
from ibsr.experiment.progress import RunProgress
from ibsr.experiment.units import Chunk, Protocol, UnitError
from ibsr.experiment.worker import ChunkCancelled, run_chunk

__all__ = ["Backend", "Keep", "LocalBackend", "stream_chunks"]

Rows = list[dict[str, Any]]
#: What the driver does with the rows of the runs a cancelled chunk had finished.
Keep = Callable[[Chunk, Rows], object]


class Backend(TypingProtocol):
    """What the driver needs of a backend."""

    #: The backend's name, recorded with the session in the store.
    name: str

    def run(
        self,
        protocol: Protocol,
        chunks: Iterable[Chunk],
        progress: RunProgress,
        keep: Keep | None = None,
    ) -> Iterator[tuple[Chunk, Rows]]:
        """Run ``chunks``, yielding each with its rows as it finishes; mark each chunk
        started, finished (after the driver has taken it) or failed on ``progress``. When
        the consumer stops (Ctrl-C), the rows of the runs that the chunks in flight had
        finished are passed to ``keep(chunk, rows)`` if the backend can recover them."""
        ...


_Handle = TypeVar("_Handle")


def stream_chunks(
    chunks: Iterable[Chunk],
    progress: RunProgress,
    *,
    start: Callable[[Chunk], _Handle],
    wait_any: Callable[[list[_Handle]], Iterable[_Handle]],
    result: Callable[[_Handle], Rows],
    cancel: Callable[[_Handle], object],
    capacity: Callable[[], int],
    salvage: Callable[[_Handle], Rows] | None = None,
    keep: Keep | None = None,
    runs_counted: bool = False,
) -> Iterator[tuple[Chunk, Rows]]:
    """What every backend does with its own ``start`` (hand a chunk to a worker),
    ``wait_any`` (the handles that finished, at least one), ``result`` (the rows of a
    finished handle, or the error of its run, raised), ``cancel`` and ``capacity`` (how
    many chunks may be in flight now).

    Only ``capacity()`` chunks are handed out at a time: an interrupted study then waits
    for those alone, an error stops the study soon, and "running" on the bar is true. After
    an error no chunk is started; those in flight finish and are yielded, then the first
    error is raised as a :class:`UnitError` naming its chunk. Handles still in flight when
    the consumer stops (Ctrl-C) are cancelled; then, given ``salvage`` (the rows of the runs
    a cancelled handle had finished, once it has stopped) and ``keep``, each cancelled
    chunk's finished runs go to ``keep(chunk, rows)``. ``runs_counted``: the backend counts
    each run on ``progress`` as it finishes (else a chunk counts when it is yielded).
    """
    todo = iter(chunks)
    pending: dict[_Handle, Chunk] = {}
    error: UnitError | None = None

    def fill() -> None:
        while error is None and len(pending) < capacity():
            chunk = next(todo, None)
            if chunk is None:
                return
            pending[start(chunk)] = chunk
            progress.started(chunk.count)

    try:
        fill()
        while pending:
            for handle in wait_any(list(pending)):
                chunk = pending.pop(handle)
                try:
                    rows = result(handle)
                except Exception as e:
                    progress.failed(chunk.count)
                    error = error or UnitError(chunk, e)
                    continue
                yield chunk, rows
                progress.finished(chunk.count, counted=runs_counted)
            fill()
    finally:
        for handle in pending:
            cancel(handle)
        if salvage is not None and keep is not None:
            for handle, chunk in pending.items():
                rows = salvage(handle)
                if rows:
                    keep(chunk, rows)
    if error is not None:
        raise error


class LocalBackend:
    """``threads`` chunks at a time in this process (``None``: one per core)."""

    name = "local"

    def __init__(self, threads: int | None = None) -> None:
        self.threads = threads or os.cpu_count() or 1

    def run(
        self,
        protocol: Protocol,
        chunks: Iterable[Chunk],
        progress: RunProgress,
        keep: Keep | None = None,
    ) -> Iterator[tuple[Chunk, Rows]]:
        """See :class:`Backend`."""
        # One token for every chunk of this call: when the consumer stops (Ctrl-C in the
        # main thread, which is waiting here), the chunks still running stop at their next
        # simulated step, so leaving the pool below does not wait for them to finish.
        token = _core.CancelToken()

        def cancel(future: Future[Rows]) -> None:
            token.cancel()
            future.cancel()

        with ThreadPoolExecutor(self.threads, thread_name_prefix="ibsr-unit") as pool:
            yield from stream_chunks(
                chunks,
                progress,
                start=lambda chunk: pool.submit(
                    run_chunk, protocol, chunk, 1, token, progress.run_finished
                ),
                wait_any=lambda futures: wait(futures, return_when=FIRST_COMPLETED)[0],
                result=Future.result,
                cancel=cancel,
                capacity=lambda: self.threads,
                salvage=_finished_rows,
                keep=keep,
                runs_counted=True,
            )


def _finished_rows(future: Future[Rows]) -> Rows:
    """The rows of the runs a cancelled chunk had finished, once it has stopped: all of them
    if it finished anyway, none if it never started or failed."""
    try:
        return future.result()
    except ChunkCancelled as e:
        return e.rows
    except Exception:  # concurrent.futures.CancelledError (never started) is one too
        return []
