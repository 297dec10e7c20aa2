"""Numpy-only model code shared by the engine, the runs, the I/O and the analysis (no Taichi)."""
