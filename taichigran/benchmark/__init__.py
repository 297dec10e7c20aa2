"""The benchmarks behind ``taichigran bench`` (its options and tables are in
:mod:`taichigran.cli.bench`): :mod:`.speed`, the engine's throughput on the paper's settled bed,
shaken, and against LAMMPS on the same state; :mod:`.contention`, runs that share the cores."""
