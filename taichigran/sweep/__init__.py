"""Sweeps and ensembles: many runs of one study, on this machine or a cluster, on Dask.

A sweep file (TOML, ``presets/sweep-*.toml``, schema in :mod:`.spec`) names families of runs:
a base preset, the parameters to vary, the seeds, per-member overrides, and optionally another
family whose results the members start from (``initial.from``). ``taichigran sweep`` expands it
into members, one run directory each, and runs them as separate processes on a Dask cluster.

- :mod:`.spec`: the sweep file, its expansion into members, member names, dependency order;
- :mod:`.layout`: the sweep directory on disk (``sweep.json``, member directories, their state);
- :mod:`.member`: the process that runs one member (``python -m taichigran.sweep.member DIR``);
- :mod:`.cluster`: the Dask cluster (local, an existing scheduler, or dask-jobqueue batch jobs);
- :mod:`.execute`: submitting members, skipping complete ones, resuming, failure isolation;
- :mod:`.progress`: the live view and ``--status``;
- :mod:`.analysis`: the member run directories of a sweep and their ensembles, for ``analyze``;
- :mod:`taichigran.cli.sweep`: the ``taichigran sweep`` command.

Nothing here imports Taichi: the members do, each in its own process.
"""
