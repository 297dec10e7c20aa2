"""``taichigran sweep``: run a sweep file's members on Dask, or show a sweep's state.

    taichigran sweep SWEEP.toml [--out DIR] [--workers N] [--threads-per-run T]
                     [--scheduler ADDRESS]
                     [--jobqueue slurm|pbs|sge --cores C --memory M [--walltime T] [--queue Q]]
    taichigran sweep --status DIR

Exit codes: 0 every member done, 1 some member failed (each is listed with its one-line error
and log), 2 bad input (the sweep file, the options; one line), 130 interrupted (the same
command continues: complete members are skipped, the others resume from their checkpoints).
"""

from __future__ import annotations

import sys

from ..errors import ExitCode, InputError

NAME = "sweep"
HELP = "run a sweep file's members on Dask (local, --scheduler, --jobqueue); --status DIR"
DESCRIPTION = ("Run a sweep file's members (one run directory each) on a Dask cluster; the same command again "
               "does only the missing work.")


def add_arguments(p) -> None:
    p.add_argument("sweep", nargs="?", metavar="SWEEP.toml", help="sweep file (see presets/sweep-*.toml)")
    p.add_argument("--status", metavar="DIR", help="show the members of the sweep in DIR and exit")
    p.add_argument("--out", metavar="DIR", help="sweep directory (default: the file's [sweep] out, else runs/FILE_STEM)")
    p.add_argument("--workers", type=int, metavar="N",
                   help="members run at once (local: default fitted to the cores; --jobqueue: batch jobs)")
    p.add_argument("--threads-per-run", type=int, metavar="T",
                   help="CPU threads of each member (run.threads; local default: cores / workers)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run on an existing Dask cluster (tcp://host:8786)")
    p.add_argument("--jobqueue", choices=("slurm", "pbs", "sge"), help="run in batch jobs through dask-jobqueue")
    p.add_argument("--cores", type=int, metavar="C", help="--jobqueue: cores per job (and threads per member)")
    p.add_argument("--memory", metavar="M", help="--jobqueue: memory per job (e.g. 16GB)")
    p.add_argument("--walltime", metavar="T", help="--jobqueue: wall time per job (e.g. 24:00:00)")
    p.add_argument("--queue", metavar="Q", help="--jobqueue: queue or partition")


def _check(args) -> None:
    if args.status and args.sweep:
        raise InputError("give a sweep file or --status DIR, not both")
    if not args.status and not args.sweep:
        raise InputError("give a sweep file (taichigran sweep SWEEP.toml) or --status DIR")
    if args.scheduler and args.jobqueue:
        raise InputError("--scheduler and --jobqueue exclude each other")
    if not args.jobqueue and any(v is not None for v in (args.cores, args.memory, args.walltime, args.queue)):
        raise InputError("--cores, --memory, --walltime and --queue go with --jobqueue")
    if args.jobqueue and (not args.cores or not args.memory):
        raise InputError("--jobqueue needs --cores C and --memory M")
    for name in ("workers", "threads_per_run", "cores"):
        value = getattr(args, name)
        if value is not None and value < 1:
            raise InputError(f"--{name.replace('_', '-')} must be >= 1, got {value}")


def run(args) -> int:
    """``taichigran sweep`` from parsed arguments; returns the exit code."""
    _check(args)
    from ..sweep import layout, status

    if args.status:
        return status.print_status(args.status)
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise InputError("taichigran sweep needs Dask: pip install 'taichigran[sweep]' "
                         "(dask[distributed] and dask-jobqueue)") from None
    from ..sweep import cluster, execute
    from ..sweep.spec import load_sweep

    # the threads of a member go into its config; locally they depend on how many members are left
    sweep = load_sweep(args.sweep, out_dir=args.out)
    todo = sum(1 for m in sweep.members
               if m.error is None and layout.member_state(layout.member_dir(sweep.out_dir, m.name)) != "done")
    threads, workers = args.threads_per_run, args.workers
    if args.jobqueue:
        threads = threads or args.cores
    elif not args.scheduler:
        workers, threads = cluster.fit_local(cluster.available_cores(), max(1, todo), workers, threads)
    sweep = load_sweep(args.sweep, out_dir=args.out, threads=threads)
    states = execute.prepare(sweep)
    outcome = execute.finished_before(sweep, states)
    skipped = len(outcome.results)
    print(f"taichigran sweep: {len(sweep.members)} members in {sweep.out_dir}: {outcome.count('done')} done before, "
          f"{outcome.count('failed')} invalid, {len(sweep.members) - skipped} to run", file=sys.stderr)
    if skipped < len(sweep.members):
        try:
            with cluster.open_cluster(n_members=len(sweep.members) - skipped, workers=workers, threads=threads,
                                      scheduler=args.scheduler, jobqueue=args.jobqueue, cores=args.cores,
                                      memory=args.memory, walltime=args.walltime, queue=args.queue,
                                      log_directory=f"{sweep.out_dir}/dask-logs") as info:
                print(f"taichigran sweep: {info.description}"
                      + (f", run.threads = {threads} per member" if threads else "")
                      + (f"; dashboard {info.dashboard}" if info.dashboard else ""), file=sys.stderr)
                record = layout.read_record(sweep.out_dir)
                with status.LiveView(record, info.slots, info.dashboard) as view:
                    futures = execute.submit(sweep, states, info.client, info.resources)
                    execute.collect(sweep, futures, outcome, on_result=view.member_ended, on_tick=view.tick)
        except KeyboardInterrupt:
            outcome.interrupted = True
    return _report(sweep, outcome, skipped)


def _report(sweep, outcome, skipped: int) -> int:
    done = outcome.count("done")
    print(f"taichigran sweep: {done} of {len(sweep.members)} members done ({skipped} skipped or invalid before), "
          f"{len(outcome.failed)} failed [{sweep.out_dir}]", file=sys.stderr)
    for r in outcome.failed:
        print(f"  {r['name']}: {r['message']} (log: {r['log']})", file=sys.stderr)
    code = outcome.exit_code
    if code == ExitCode.INTERRUPTED:
        print(f"taichigran sweep: interrupted; the same command continues: taichigran sweep {sweep.path} "
              f"--out {sweep.out_dir}", file=sys.stderr)
    elif done:
        print(f"taichigran sweep: analyze with: taichigran analyze {sweep.out_dir}", file=sys.stderr)
    return code
