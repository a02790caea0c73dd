"""Run one identification over many flights: resumable, isolated items on Dask.

:func:`run_batch` applies an item runner (a picklable callable that identifies
one :class:`BatchItem` and returns its result record and :class:`ItemOutcome`)
to every item, on a ``dask.distributed`` cluster: a local one started for the
batch (``workers`` processes, one thread each) or an existing one
(``scheduler`` address or a ``client``). ``workers=0`` runs the items one after
another in this process (no Dask), which is what a debugger wants.

Each item is written atomically, by the worker that ran it, to
``OUTPUT/items/<key>.json`` (the item's full result record and its outcome);
``key`` hashes the item's data (file content, segment) and the case, so a rerun
of the same batch skips every finished item and reruns only the new, changed or
failed ones. A failed item (a typed :class:`~aerosid.AerosidError`, any other
exception, or a worker process that died on it) is recorded with its error in
``OUTPUT/items/<key>.failed.json`` and in the summary; it never stops the other
items.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from aerosid.batch.fleet import ItemOutcome
from aerosid.errors import AerosidError, BatchError

__all__ = ["BatchItem", "BatchResult", "item_key", "run_batch"]

_CHUNK = 1 << 20


@dataclass(frozen=True)
class BatchItem:
    """One flight (file) of a batch, or a time segment of it.

    Attributes
    ----------
    path : Path
        The data file.
    t_start, t_end : float or None
        Segment limits [s] in the file's own time (None: from the start / to the end).
    """

    path: Path
    t_start: float | None = None
    t_end: float | None = None

    @property
    def label(self) -> str:
        """``file`` or ``file[t_start:t_end]``."""
        if self.t_start is None and self.t_end is None:
            return self.path.name
        a = "" if self.t_start is None else f"{self.t_start:g}"
        b = "" if self.t_end is None else f"{self.t_end:g}"
        return f"{self.path.name}[{a}:{b}]"


def _file_digest(path: Path) -> str:
    h = hashlib.sha256()
    try:
        with open(path, "rb") as fh:
            while block := fh.read(_CHUNK):
                h.update(block)
    except OSError as exc:            # the item will fail with its own typed error
        h.update(f"unreadable {path}: {exc.strerror}".encode())
    return h.hexdigest()


def item_key(item: BatchItem, case_digest: str) -> str:
    """Hash (hex, 20 characters) of the item's data content, segment and the case."""
    h = hashlib.sha256()
    h.update(case_digest.encode())
    h.update(_file_digest(item.path).encode())
    h.update(json.dumps([item.t_start, item.t_end]).encode())
    return h.hexdigest()[:20]


@dataclass(frozen=True, eq=False)
class BatchResult:
    """All items of a batch.

    Attributes
    ----------
    outcomes : tuple of ItemOutcome
        In the order of the items given.
    output : Path
        The batch's output folder.
    skipped : int
        Items found finished from an earlier run (not run again).
    wall_seconds : float
        Wall-clock time of this run [s].
    """

    outcomes: tuple[ItemOutcome, ...]
    output: Path
    skipped: int
    wall_seconds: float

    @property
    def n_ok(self) -> int:
        return sum(o.ok for o in self.outcomes)

    @property
    def n_failed(self) -> int:
        return sum(not o.ok for o in self.outcomes)

    @property
    def failed(self) -> tuple[ItemOutcome, ...]:
        """The items that failed, with their errors."""
        return tuple(o for o in self.outcomes if not o.ok)

    def summary(self) -> str:
        """Counts, then one line per failed item with its error."""
        cpu = [o.cpu_seconds for o in self.outcomes if o.ok and o.cpu_seconds > 0]
        lines = [f"batch: {len(self.outcomes)} items, {self.n_ok} identified "
                 f"({self.skipped} from an earlier run), {self.n_failed} failed; "
                 f"wall {self.wall_seconds:.1f} s"
                 + (f", CPU per item {sum(cpu) / len(cpu):.3f} s" if cpu else "")]
        lines += [f"  failed: {o.label}: {o.error}" for o in self.failed]
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """JSON-ready dict: counts and every item's outcome."""
        return {"output": str(self.output), "items": len(self.outcomes), "ok": self.n_ok,
                "failed": self.n_failed, "skipped": self.skipped,
                "wall_seconds": self.wall_seconds,
                "outcomes": [o.to_dict() for o in self.outcomes]}


def _failed(key: str, item: BatchItem, exc: BaseException, cpu: float) -> ItemOutcome:
    kind = type(exc).__name__
    text = str(exc) if isinstance(exc, AerosidError) else f"internal error: {exc}"
    return ItemOutcome(key=key, label=item.label, status="failed", error=f"{kind}: {text}",
                       cpu_seconds=cpu)


def execute_item(runner: Callable, item: BatchItem, key: str, output: str) -> dict:
    """Run one item and write its record atomically; returns the outcome as a dict.

    This is the task a Dask worker runs. Every exception of the item is caught and
    recorded (the batch goes on); the outcome of a finished item is in
    ``items/<key>.json``, that of a failed one in ``items/<key>.failed.json``.
    """
    from aerosid.io.results import write_json, write_text

    folder = Path(output) / "items"
    start = time.process_time()
    try:
        record, outcome = runner(item, key)
    except Exception as exc:  # noqa: BLE001 - isolation: any failure stays with its item
        outcome = _failed(key, item, exc, time.process_time() - start)
        write_json(folder / f"{key}.failed.json", {"outcome": outcome.to_dict()})
        return outcome.to_dict()
    cpu = time.process_time() - start
    result_file = folder / f"{key}.json"
    outcome = ItemOutcome(**{**outcome.__dict__, "cpu_seconds": cpu,
                             "result_file": str(result_file),
                             "estimates": dict(outcome.estimates), "std": dict(outcome.std),
                             "fit_percent": dict(outcome.fit_percent),
                             "conditions": dict(outcome.conditions)})
    # compact JSON (the C encoder: an indented dump of the time histories costs more
    # than the estimate itself)
    write_text(result_file, json.dumps({"outcome": outcome.to_dict(), "result": record},
                                       allow_nan=False))
    (folder / f"{key}.failed.json").unlink(missing_ok=True)
    return outcome.to_dict()


def _finished(folder: Path, key: str) -> ItemOutcome | None:
    path = folder / f"{key}.json"
    try:
        return ItemOutcome.from_dict(json.loads(path.read_text(encoding="utf-8"))["outcome"])
    except (OSError, ValueError, KeyError, TypeError):
        return None                   # absent or unreadable: run the item again


def _client(client, scheduler, workers):
    """(client, cleanup) for the batch: given, connected to ``scheduler``, or a local cluster."""
    if client is not None:
        return client, lambda: None
    try:
        import dask
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise BatchError("aerosid batch needs Dask: pip install 'aerosid[dask]'") from None
    # a worker that dies on an item (e.g. a crashing reader) fails that item only
    dask.config.set({"distributed.scheduler.allowed-failures": 0})
    if scheduler:
        try:
            c = Client(scheduler, timeout=10)
        except OSError as exc:
            raise BatchError(f"cannot connect to the Dask scheduler {scheduler}: {exc}") from None
        return c, c.close
    import logging

    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                           dashboard_address=None, silence_logs=logging.ERROR)
    c = Client(cluster)

    def close():
        c.close()
        cluster.close()

    return c, close


def run_batch(runner: Callable, items: Sequence[BatchItem], output, *, case_digest: str,
              workers: int | None = None, scheduler: str | None = None, client=None,
              on_progress: Callable[[ItemOutcome, int, int], None] | None = None
              ) -> BatchResult:
    """Identify every item, skipping those finished by an earlier run.

    Parameters
    ----------
    runner : callable
        ``runner(item, key) -> (record, outcome)``: identifies one item and returns
        its JSON-ready result record and :class:`ItemOutcome`. Must be picklable
        (a module-level function or a frozen dataclass instance) to run on Dask.
    items : sequence of BatchItem
    output : path-like
        Output folder (``items/`` below it holds one file per item).
    case_digest : str
        Hash of the case (part of each item's key).
    workers : int, optional
        Processes of the local cluster (default: the machine's cores); 0 runs the
        items in this process, one after another.
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://host:8786``).
    client : dask.distributed.Client, optional
        An existing client (takes precedence over ``scheduler``).
    on_progress : callable, optional
        Called as ``on_progress(outcome, done, total)`` after every item (also the
        skipped ones).

    Returns
    -------
    BatchResult
    """
    if not items:
        raise BatchError("the batch has no items (no data files matched)")
    if workers is not None and (not isinstance(workers, int) or workers < 0):
        raise BatchError(f"workers must be a non-negative integer, got {workers!r}")
    t0 = time.perf_counter()
    output = Path(output).resolve()
    folder = output / "items"
    folder.mkdir(parents=True, exist_ok=True)
    keys = [item_key(it, case_digest) for it in items]
    outcomes: list[ItemOutcome | None] = [_finished(folder, k) for k in keys]
    skipped = sum(o is not None for o in outcomes)
    total, done = len(items), 0
    for o in outcomes:
        if o is not None and on_progress:
            done += 1
            on_progress(o, done, total)
    todo = [i for i, o in enumerate(outcomes) if o is None]
    if todo and workers == 0 and client is None and scheduler is None:
        for i in todo:
            outcomes[i] = ItemOutcome.from_dict(execute_item(runner, items[i], keys[i],
                                                             str(output)))
            done += 1
            if on_progress:
                on_progress(outcomes[i], done, total)
    elif todo:
        c, close = _client(client, scheduler, workers)
        try:
            from dask.distributed import as_completed

            futures = {c.submit(execute_item, runner, items[i], keys[i], str(output),
                                key=f"aerosid-item-{keys[i]}", pure=False): i for i in todo}
            for fut in as_completed(futures):
                i = futures[fut]
                try:
                    outcomes[i] = ItemOutcome.from_dict(fut.result())
                except Exception as exc:  # noqa: BLE001 - the worker died on this item
                    outcomes[i] = _failed(keys[i], items[i], exc, math.nan)
                done += 1
                if on_progress:
                    on_progress(outcomes[i], done, total)
        finally:
            close()
    return BatchResult(tuple(outcomes), output, skipped, time.perf_counter() - t0)
