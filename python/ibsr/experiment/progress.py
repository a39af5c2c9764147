"""Progress of an experiment's runs, drawn by ``tqdm`` on a stream of the caller's choosing.

On a terminal the bar redraws one line in place. On anything else (a log file, a pipe, CI)
carriage-return redraws would pile up into one garbled line, so there each update is a line
of its own, about one per tenth of the work. Without a stream nothing is written.
"""

from __future__ import annotations

import math
import threading
from typing import IO, Any

from tqdm import tqdm

__all__ = ["RunProgress"]


class _LogLines(tqdm):
    """A tqdm bar that writes each refresh as a whole line, for streams that are not terminals.

    ``display`` is tqdm's documented extension point for other front ends.
    """

    def display(self, msg: str | None = None, pos: int | None = None) -> bool:
        """Write the bar (or ``msg``) as one line; an empty ``msg`` (tqdm clearing the bar
        when it closes) writes nothing."""
        text = self.__str__() if msg is None else msg
        if not text:
            return False
        self.fp.write(text + "\n")
        self.fp.flush()
        return True


class RunProgress:
    """A count of finished runs out of ``total`` on ``stream`` (``None``: silent), with the
    runs in flight and the failed ones, and tqdm's rate and ETA.

    Use it as a context manager. Either pass :meth:`run_finished` as the ``progress``
    callback of ``ibsr._core.run_experiment`` (the native worker threads call it, each
    holding the GIL for the call, as their runs finish), or, from a backend that runs
    chunks of units, call :meth:`started`, :meth:`finished` and :meth:`failed` with the
    chunk's size. ``done`` units (already in a resumed store) count as finished from the
    start; the rate and ETA count only the new ones. :meth:`describe` names the work.
    """

    def __init__(self, total: int, stream: IO[str] | None, *, done: int = 0) -> None:
        # tqdm's update() adds to its count outside its own lock; the worker threads call
        # run_finished concurrently, so the count is guarded here.
        self._lock = threading.Lock()
        self._running = 0
        self._failed = 0
        self._note = ""
        common: dict[str, Any] = {
            "total": total,
            "initial": done,
            "unit": "runs",
            "disable": stream is None,
        }
        if stream is not None and stream.isatty():
            self._bar: tqdm[Any] = tqdm(file=stream, dynamic_ncols=True, **common)
        else:
            self._bar = _LogLines(
                file=stream,
                # A line per tenth of the runs, however fast they go, and no extra line
                # from tqdm's monitor thread when a run takes long.
                miniters=max(1, math.ceil(total / 10)),
                mininterval=0,
                maxinterval=math.inf,
                leave=False,
                **common,
            )

    def run_finished(self, _finished: int = 0) -> None:
        """Count one finished run (the argument, ``run_experiment``'s count, is ignored:
        one bar spans several calls)."""
        with self._lock:
            self._bar.update(1)

    def started(self, n: int) -> None:
        """``n`` units were handed to a worker."""
        with self._lock:
            self._running += n
            self._show()

    def finished(self, n: int, *, counted: bool = False) -> None:
        """``n`` units handed out earlier finished (and are in the store); ``counted``: the
        backend already counted each with :meth:`run_finished` as it finished."""
        with self._lock:
            self._running -= n
            self._show()
            if counted:
                self._bar.refresh()
            else:
                self._bar.update(n)

    def failed(self, n: int) -> None:
        """``n`` units handed out earlier failed."""
        with self._lock:
            self._running -= n
            self._failed += n
            self._show()
            self._bar.refresh()

    def describe(self, note: str) -> None:
        """Show ``note`` (the condition being run) after the bar from its next redraw on."""
        with self._lock:
            self._note = note
            self._show()

    def _show(self) -> None:
        parts = []
        if self._running or self._failed:
            parts.append(f"running {self._running}, failed {self._failed}")
        if self._note:
            parts.append(self._note)
        self._bar.set_postfix_str("; ".join(parts), refresh=False)

    def __enter__(self) -> RunProgress:
        return self

    def __exit__(self, *exc: object) -> None:
        # The last tenth may not have been drawn: draw the final count before closing.
        if not self._bar.disable and self._bar.n != self._bar.last_print_n:
            self._bar.refresh()
        self._bar.close()
