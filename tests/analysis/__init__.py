"""Tests of taichigran.analysis (a package, so that test_msd.py here and tests/run/test_msd.py coexist)."""
