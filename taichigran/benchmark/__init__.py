"""The benchmarks behind ``taichigran bench``: the contention of runs that share the cores (:mod:`.contention`)."""
