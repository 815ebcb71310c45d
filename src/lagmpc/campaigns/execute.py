"""Running a campaign's batches: serially, on a local process pool, or on Dask.

A task is a batch of run indices; a worker rebuilds each run's configuration from the
:class:`~.spec.CampaignSpec` (seeds and draws are pure functions of the run index) and calls
the runner. The driver (this process) writes each finished batch as one part file
(:mod:`.store`), so a lost worker loses only unfinished batches: Dask resubmits them
(``retries``) and the process pool path resubmits them on a fresh pool. Runs already recorded
in the output directory are not scheduled again, so every run is recorded exactly once.

Records hold, besides what the runner returns: ``run``, ``point``, ``replicate``, ``seed``
(the run seed), ``param:<key>`` per varied key, ``status`` and ``message`` when the runner
raised (``status = 'error'``), and ``time.wall_s``. Columns named ``time.*`` are wall-clock
measurements and differ between executions; every other column is a deterministic function
of the spec and the run index on a given machine and library build.
"""

from __future__ import annotations

import importlib
import importlib.util
import math
import os
import sys
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .spec import CampaignSpec, apply_parameters
from .store import finished_runs, open_campaign, write_part

__all__ = [
    "HAVE_DASK",
    "ExecutionReport",
    "default_batch_size",
    "resolve_runner",
    "run_batch",
    "run_campaign",
]

HAVE_DASK = importlib.util.find_spec("distributed") is not None
"""Whether dask.distributed is installed (checked without importing it)."""

_RUNNERS: dict[str, Callable[..., Mapping[str, Any]]] = {}


def resolve_runner(name: str) -> Callable[..., Mapping[str, Any]]:
    """Import ``"module:function"`` (memoised per process)."""
    fn = _RUNNERS.get(name)
    if fn is None:
        mod, _, attr = name.partition(":")
        fn = getattr(importlib.import_module(mod), attr)
        _RUNNERS[name] = fn
    return fn


def _scalar(v: Any) -> Any:
    """numpy scalars -> Python scalars (records hold plain data)."""
    if hasattr(v, "item") and not isinstance(v, list | dict | str):
        return v.item()
    return v


def run_one(spec: CampaignSpec, run: int) -> dict[str, Any]:
    """The record of run ``run`` of ``spec`` (runner exceptions become ``status='error'``)."""
    t0 = time.perf_counter()
    point, rep = spec.locate(run)
    rseed, values = spec.run_parameters(run)
    rec: dict[str, Any] = {"run": int(run), "point": point, "replicate": rep, "seed": rseed}
    rec.update({f"param:{k}": _scalar(v) for k, v in values.items()})
    try:
        cfg = apply_parameters(spec.base, values, rseed, spec.seed_key)
        out = resolve_runner(spec.runner)(cfg, spec.base, spec.options)
        rec.update({k: _scalar(v) for k, v in out.items()})
    except Exception as exc:  # a failing run is a result, not a crash of the campaign
        rec.update({"status": "error", "completed": False,
                    "message": f"{type(exc).__name__}: {exc}"})
    rec["time.wall_s"] = time.perf_counter() - t0
    return rec


def run_batch(spec: CampaignSpec | Mapping[str, Any], runs: Sequence[int]) -> list[dict[str, Any]]:
    """Records of the runs ``runs`` (the unit of work shipped to a worker)."""
    if not isinstance(spec, CampaignSpec):
        spec = CampaignSpec.from_dict(spec)
    return [run_one(spec, r) for r in runs]


def default_batch_size(n_todo: int, workers: int) -> int:
    """About 8 batches per worker, at most 64 runs per batch, at least 1."""
    return max(1, min(64, math.ceil(n_todo / max(1, 8 * workers))))


def _batches(todo: Sequence[int], size: int) -> list[list[int]]:
    return [list(todo[i:i + size]) for i in range(0, len(todo), size)]


@dataclass(frozen=True)
class ExecutionReport:
    """What :func:`run_campaign` did."""

    out: Path
    n_runs: int
    skipped: int
    ran: int
    failed: int
    executor: str
    workers: int
    batch_size: int
    wall_s: float
    dashboard: str | None
    resubmitted: int


class _Progress:
    """tqdm on stderr when it is a terminal and not quiet; otherwise silent."""

    def __init__(self, total: int, quiet: bool) -> None:
        self.bar = None
        self.failed = 0
        if not quiet and total and sys.stderr.isatty():
            try:
                from tqdm import tqdm

                self.bar = tqdm(total=total, file=sys.stderr, unit="run", dynamic_ncols=True,
                                smoothing=0.1)
            except ImportError:
                self.bar = None

    def update(self, records: Sequence[Mapping[str, Any]]) -> None:
        self.failed += sum(not r.get("completed", False) for r in records)
        if self.bar is not None:
            self.bar.update(len(records))
            self.bar.set_postfix(failed=self.failed, refresh=False)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _serial(spec: CampaignSpec, batches: list[list[int]]) -> Iterator[list[dict[str, Any]]]:
    for b in batches:
        yield run_batch(spec, b)


def _pool(spec: CampaignSpec, batches: list[list[int]], workers: int, stats: dict[str, int]
          ) -> Iterator[list[dict[str, Any]]]:
    import multiprocessing as mp

    ctx = mp.get_context("forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn")
    pending = list(range(len(batches)))
    attempts = 0
    while pending:
        attempts += 1
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as ex:
            futs = {ex.submit(run_batch, spec.to_dict(), batches[i]): i for i in pending}
            try:
                while futs:
                    done, _ = wait(futs, return_when=FIRST_COMPLETED)
                    for f in done:
                        i = futs.pop(f)
                        res = f.result()
                        pending.remove(i)
                        yield res
            except BrokenProcessPool:
                if attempts > 3:
                    raise
                stats["resubmitted"] += len(pending)


def _client(scheduler: str | None, workers: int) -> tuple[Any, Any]:
    from distributed import Client, LocalCluster

    if scheduler:
        return Client(scheduler), None
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                           dashboard_address=":0")
    return Client(cluster), cluster


def _dask(spec: CampaignSpec, batches: list[list[int]], client: Any, stats: dict[str, int]
          ) -> Iterator[list[dict[str, Any]]]:
    from distributed import as_completed

    sd = spec.to_dict()
    token = spec.fingerprint()[:12]
    futs = [client.submit(run_batch, sd, b, key=f"lagmpc-batch-{token}-{b[0]}-{b[-1]}",
                          retries=5, pure=False) for b in batches]
    for fut in as_completed(futs):
        yield fut.result()
        fut.release()


def _choose_executor(executor: str, scheduler: str | None, n_workers: int,
                     say: Callable[[str], None]) -> str:
    """The executor ``'auto'`` stands for (see :func:`run_campaign`), checked."""
    if executor not in ("auto", "serial", "processes", "dask"):
        raise ValueError("Parameter executor must be one of 'auto', 'serial', 'processes', "
                         f"'dask', got {executor!r}")
    if executor == "auto":
        if scheduler:
            executor = "dask"
        elif n_workers == 1:
            executor = "serial"
        elif HAVE_DASK:
            executor = "dask"
        else:
            say("dask.distributed is not installed (pip install 'lagmpc[distributed]'): "
                "using a local process pool")
            executor = "processes"
    if executor == "dask" and not HAVE_DASK:
        raise ImportError("executor 'dask' needs dask.distributed: "
                          "pip install 'lagmpc[distributed]'")
    return executor


def run_campaign(spec: CampaignSpec, out: str | Path, *, executor: str = "auto",
                 workers: int | None = None, batch_size: int | None = None,
                 scheduler: str | None = None, quiet: bool = False,
                 log: Callable[[str], None] | None = None,
                 on_batch: Callable[[Sequence[Mapping[str, Any]]], None] | None = None
                 ) -> ExecutionReport:
    """Run the unfinished runs of ``spec`` into ``out`` and return what was done.

    Parameters
    ----------
    spec : CampaignSpec
    out : path
        Output directory (created; resumed if it holds the same campaign).
    executor : {'auto', 'serial', 'processes', 'dask'}
        'auto': Dask when a scheduler address is given (``scheduler`` or the
        ``DASK_SCHEDULER_ADDRESS`` environment variable) or when dask.distributed is installed
        and ``workers != 1`` (a ``LocalCluster`` of ``workers`` single-threaded processes);
        without Dask a local process pool; 'serial' when ``workers == 1``.
    workers : int, optional
        Local worker processes (default: ``os.cpu_count()``); ignored with a scheduler.
    batch_size : int, optional
        Runs per task (default: about 8 batches per worker, at most 64 runs).
    scheduler : str, optional
        Address of an existing Dask scheduler, e.g. ``tcp://host:8786``.
    quiet : bool
        No progress bar (it is also off when stderr is not a terminal).
    log : callable, optional
        Receives one-line status messages (executor chosen, dashboard address).
    on_batch : callable, optional
        Called with each finished batch's records after they are written.

    Raises
    ------
    CampaignDirError
        ``out`` holds a different campaign.
    ImportError
        ``executor='dask'`` without dask.distributed installed.
    """
    say = log or (lambda _m: None)
    t0 = time.perf_counter()
    out = open_campaign(out, spec)
    done = finished_runs(out)
    todo = [i for i in range(spec.n_runs) if i not in done]
    scheduler = scheduler or os.environ.get("DASK_SCHEDULER_ADDRESS") or None
    n_workers = int(workers) if workers is not None else (os.cpu_count() or 1)
    if n_workers < 1:
        raise ValueError(f"Parameter workers must be a positive integer, got {workers}")
    executor = _choose_executor(executor, scheduler, n_workers, say)
    size = (int(batch_size) if batch_size is not None
            else default_batch_size(len(todo), n_workers))
    if size < 1:
        raise ValueError(f"Parameter batch_size must be a positive integer, got {batch_size}")
    batches = _batches(todo, size)
    if done:
        say(f"resuming {out}: {len(done)} of {spec.n_runs} runs already recorded")
    stats = {"resubmitted": 0}
    client = cluster = None
    dashboard = None
    progress = _Progress(len(todo), quiet)
    ran = failed = 0
    try:
        if not batches:
            stream: Iterable[list[dict[str, Any]]] = ()
        elif executor == "serial":
            stream = _serial(spec, batches)
        elif executor == "processes":
            say(f"local process pool: {n_workers} workers, {len(batches)} batches of <= {size}")
            stream = _pool(spec, batches, n_workers, stats)
        else:
            client, cluster = _client(scheduler, n_workers)
            dashboard = getattr(client, "dashboard_link", None)
            n_workers = len(client.scheduler_info().get("workers", {})) or n_workers
            where = scheduler or "a local cluster"
            say(f"dask on {where}: {n_workers} workers, {len(batches)} batches of <= {size}; "
                f"dashboard {dashboard}")
            stream = _dask(spec, batches, client, stats)
        for recs in stream:
            write_part(out, recs)
            ran += len(recs)
            failed += sum(not r.get("completed", False) for r in recs)
            progress.update(recs)
            if on_batch is not None:
                on_batch(recs)
    finally:
        progress.close()
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    return ExecutionReport(out=out, n_runs=spec.n_runs, skipped=len(done), ran=ran,
                           failed=failed, executor=executor, workers=n_workers,
                           batch_size=size, wall_s=time.perf_counter() - t0,
                           dashboard=dashboard, resubmitted=stats["resubmitted"])
