"""The Dask cluster a sweep runs on: a local one, an existing scheduler, or batch jobs.

- local (default): ``distributed.LocalCluster`` of worker processes; workers x threads per run
  fitted to the cores (:func:`fit_local`);
- ``--scheduler ADDRESS``: the workers of an existing cluster (they must be able to import
  taichigran and see the sweep directory); how many members run at once is theirs to say;
- ``--jobqueue slurm|pbs|sge``: ``dask-jobqueue`` submits one batch job per worker; each job
  runs one member at a time (worker resource ``member=1``) with ``--cores`` threads.

On the clusters made here every worker offers the resource ``member=1`` and every member asks
for it, so a worker runs one member at a time whatever its thread count.
"""

from __future__ import annotations

import contextlib
import logging
import os
from dataclasses import dataclass

from ..errors import InputError

JOBQUEUES = ("slurm", "pbs", "sge")
RESOURCES = {"member": 1}


@dataclass
class ClusterInfo:
    """What the sweep needs to know of its cluster: the client, the resources a member asks for
    (None on a foreign cluster), how many members run at once (None: unknown), the dashboard
    link (or None) and a one-line description."""

    client: object
    resources: dict | None
    slots: int | None
    dashboard: str | None
    description: str


def available_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def fit_local(cores: int, n_members: int, workers: int | None = None, threads: int | None = None) -> tuple[int, int]:
    """(workers, threads per run) on ``cores`` cores: the given ones, else as many one-member
    workers as there are members to run (at most the cores), sharing the cores among them."""
    if workers is not None and workers < 1 or threads is not None and threads < 1:
        raise InputError("--workers and --threads-per-run must be >= 1")
    if workers is None:
        workers = max(1, min(n_members, cores // (threads or 1)))
    if threads is None:
        threads = max(1, cores // workers)
    return workers, threads


def _dashboard_address():
    """":0" (any free port) when the dashboard can be served (it needs bokeh), else None."""
    try:
        import bokeh  # noqa: F401
    except ImportError:
        return None
    return ":0"


def jobqueue_cluster(system: str, *, cores: int, memory: str, walltime: str | None = None, queue: str | None = None,
                     log_directory: str | None = None, job_name: str = "taichigran-sweep"):
    """An unscaled dask-jobqueue cluster (SLURMCluster, PBSCluster or SGECluster) whose jobs each
    hold one worker process with ``cores`` threads and the resource member=1. Its
    ``job_script()`` is the batch script it submits."""
    import dask_jobqueue

    classes = {"slurm": dask_jobqueue.SLURMCluster, "pbs": dask_jobqueue.PBSCluster, "sge": dask_jobqueue.SGECluster}
    if system not in classes:
        raise InputError(f"--jobqueue must be one of {', '.join(JOBQUEUES)}, got {system!r}")
    if not cores or cores < 1 or not memory:
        raise InputError("--jobqueue needs --cores C (>= 1) and --memory M (e.g. 16GB)")
    kwargs = dict(cores=cores, memory=memory, processes=1, job_name=job_name,
                  worker_extra_args=["--resources", ",".join(f"{k}={v}" for k, v in RESOURCES.items())],
                  scheduler_options={"dashboard_address": ":0"})  # any free port; the link is printed
    if walltime:
        kwargs["walltime"] = walltime
    if queue:
        kwargs["queue"] = queue
    if log_directory:
        kwargs["log_directory"] = log_directory
    try:
        return classes[system](**kwargs)
    except ValueError as exc:
        raise InputError(f"--jobqueue {system}: {exc}") from None


@contextlib.contextmanager
def open_cluster(*, n_members: int, workers: int | None = None, threads: int | None = None,
                 scheduler: str | None = None, jobqueue: str | None = None, cores: int | None = None,
                 memory: str | None = None, walltime: str | None = None, queue: str | None = None,
                 log_directory: str | None = None):
    """Start (or connect to) the cluster; yields a :class:`ClusterInfo`; closes what it started."""
    from distributed import Client, LocalCluster

    with contextlib.ExitStack() as stack:
        if scheduler:
            try:
                client = stack.enter_context(Client(scheduler, timeout="30s"))
            except (OSError, TimeoutError) as exc:
                raise InputError(f"cannot connect to the Dask scheduler at {scheduler}: {exc}") from None
            n = len(client.scheduler_info().get("workers", {}))
            yield ClusterInfo(client, None, None, client.dashboard_link,
                              f"scheduler {scheduler} ({n} workers now)")
            return
        if jobqueue:
            cluster = stack.enter_context(jobqueue_cluster(jobqueue, cores=cores, memory=memory, walltime=walltime,
                                                           queue=queue, log_directory=log_directory))
            jobs = max(1, min(workers or n_members, n_members))
            cluster.scale(jobs=jobs)
            client = stack.enter_context(Client(cluster))
            yield ClusterInfo(client, dict(RESOURCES), jobs, _link(client),
                              f"{jobqueue} batch jobs: up to {jobs} x {cores} cores, {memory}"
                              + (f", walltime {walltime}" if walltime else "") + (f", queue {queue}" if queue else ""))
            return
        n_workers, _ = fit_local(available_cores(), n_members, workers, threads)
        cluster = stack.enter_context(LocalCluster(
            n_workers=n_workers, threads_per_worker=1, processes=True, resources=dict(RESOURCES),
            dashboard_address=_dashboard_address(), silence_logs=logging.ERROR,
        ))
        client = stack.enter_context(Client(cluster))
        yield ClusterInfo(client, dict(RESOURCES), n_workers, _link(client),
                          f"local cluster: {n_workers} workers")


def _link(client):
    return client.dashboard_link if _dashboard_address() is not None else None
