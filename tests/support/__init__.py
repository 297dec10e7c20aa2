"""Shared test helpers (imported as ``support.NAME``; pytest puts tests/ on sys.path)."""
