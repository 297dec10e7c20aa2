"""The Taichi engine: :class:`~taichigran.engine.simulation.Simulation` and what it is made of.

Physics (``@ti.func``, docs/model.md): :mod:`.contacts` (the contact law), :mod:`.forces` (pair,
gravity and wall forces per particle), :mod:`.integrator` (velocity Verlet), :mod:`.container`
(the walls and their motion), :mod:`.neighbors` (cell and Verlet lists), :mod:`.state` (the
per-particle fields). Time stepping: :mod:`.step` (the per-particle step operations),
:mod:`.cpu_schedule` (one launch per call, CPU workers), :mod:`.per_step_schedule` (two launches per
step). Around them: :mod:`.diagnostics`, :mod:`.pool` (engine reuse), :mod:`.checkpoint`,
:mod:`.protocol` (insert, settle, shake), :mod:`.runtime` (Taichi initialization).
"""
