"""The ``ray`` backend: each chunk of units is a Ray task on whichever node has a free CPU.

A task is :func:`ibsr.experiment.units.run_chunk` on one CPU: one call of the native core
(GIL released) that returns the chunk's compact store rows; the driver streams them back
with ``ray.wait`` as tasks finish and writes the store itself. A task whose worker or node
dies is retried by Ray (``max_retries``); an error inside a run (a bad parameter, a missing
scene file) is not (``retry_exceptions=False``): it stops the study and is reported with its
chunk. Ray is an optional extra: without it, making this backend fails at once, naming it.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Iterator
from typing import Any

from ibsr.experiment.backends import Keep, stream_chunks
from ibsr.experiment.extras import import_extra
from ibsr.experiment.progress import RunProgress
from ibsr.experiment.units import Chunk, Protocol, StudyError
from ibsr.experiment.worker import run_chunk

__all__ = ["MAX_RETRIES", "RayBackend"]

#: How many times Ray reruns a task whose worker process or node died.
MAX_RETRIES = 4

_INSTALL = "pip install 'ibsr[ray]'"


def _import_ray() -> Any:
    # Ray is optional and its import takes about a second: it is imported when this backend
    # is made, not with the package, and its absence is a clear error then.
    ray = import_extra("ray")
    if ray is None:
        raise StudyError(f"--backend ray needs Ray, an optional extra: {_INSTALL}")
    return ray


class RayBackend:
    """Chunks as Ray tasks on the cluster at ``address`` (``None``: a Ray session already
    started in this process, else a new local one on ``threads`` CPUs; ``"auto"``: the
    cluster started with ``ray start`` on this machine)."""

    name = "ray"

    def __init__(self, *, address: str | None = None, threads: int | None = None) -> None:
        self._ray = _import_ray()
        self.address = address
        self.threads = threads

    def _connect(self) -> bool:
        """Connect to (or start) Ray; ``True`` if this call started the session."""
        ray = self._ray
        if ray.is_initialized():
            return False
        options: dict[str, Any] = {"logging_level": logging.WARNING, "log_to_driver": False}
        address = self.address
        if address is None:
            # "local": a new local instance even where RAY_ADDRESS is set or a `ray start`
            # cluster runs on this machine (ray.init's own default would join that one, and
            # then refuse num_cpus).
            address = "local"
            options.update(num_cpus=self.threads, include_dashboard=False)
        ray.init(address=address, **options)
        return True

    def run(
        self,
        protocol: Protocol,
        chunks: Iterable[Chunk],
        progress: RunProgress,
        keep: Keep | None = None,
    ) -> Iterator[tuple[Chunk, list[dict[str, Any]]]]:
        """See :class:`ibsr.experiment.backends.Backend`; ``keep`` is never called (a
        cancelled task's worker is killed with its finished runs)."""
        ray = self._ray
        started = self._connect()
        task = ray.remote(num_cpus=1, max_retries=MAX_RETRIES, retry_exceptions=False)(run_chunk)

        def result(ref: Any) -> list[dict[str, Any]]:
            """The task's rows; the run's own error (not retried) as itself, not in Ray's
            wrapper. Any other ``RayError`` means Ray gave up on the task (its retries
            spent, or it cannot be scheduled): its units are lost for now, a resume runs
            them."""
            try:
                rows: list[dict[str, Any]] = ray.get(ref)
            except ray.exceptions.RayTaskError as e:
                raise e.cause from None
            return rows

        try:
            protocol_ref = ray.put(protocol)
            yield from stream_chunks(
                chunks,
                progress,
                start=lambda chunk: task.remote(protocol_ref, chunk),
                wait_any=lambda refs: ray.wait(refs, num_returns=1)[0],
                result=result,
                cancel=lambda ref: ray.cancel(ref, force=True),
                # About one task per CPU of the cluster, counted again as nodes come and go.
                capacity=lambda: max(1, int(ray.cluster_resources().get("CPU", 1))),
            )
        finally:
            if started:
                ray.shutdown()
