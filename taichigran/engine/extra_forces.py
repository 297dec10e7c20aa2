"""User force terms compiled into the step: per-particle extra forces and torques.

An extra force is a Taichi function of one particle, written by the user::

    @ti.func
    def air_drag(i, x, v, omega, radius, mass, t, p):
        return -p.gamma * mass * v, ti.Vector([0.0, 0.0, 0.0])

with ``i`` the particle index, ``x``, ``v``, ``omega`` its position [m], velocity [m/s] and
angular velocity [1/s] (vec3, f64), ``radius`` [m], ``mass`` [kg], ``t`` the shaking time [s]
(0 before shaking starts) and ``p`` the term's parameters: a Taichi struct whose members are the
names of ``params`` (a number: f64; a list of k numbers: a k-vector of f64), or 0.0 when it has
none. It returns (force [N], torque [N m]) as two vec3. It reads the state of the force
evaluation (positions at t + dt, the half-kicked velocities, as the contact forces do).

The terms are compiled into the kernels of both schedules (:mod:`~.cpu_schedule`,
:mod:`~.per_step_schedule`) with ``ti.static``: sweep 2 (:func:`~.forces.complete_force`) adds
them after the walls, in the order given, so a term costs its arithmetic, not a kernel launch.
Their parameters live in a field, so that they can change between steps
(:meth:`ExtraForceTerms.set`, ``Simulation.set_force_parameters``) without recompiling.

The slow path for code that needs a whole kernel is ``Simulation.force_hooks`` (why both exist:
:class:`~taichigran.engine.simulation.Simulation`'s module docstring).
"""


import inspect
import math
from dataclasses import dataclass, field

import taichi as ti

from ..errors import InputError

vec3 = ti.types.vector(3, ti.f64)

#: the arguments of an extra force function, in order
ARGUMENTS = ("i", "x", "v", "omega", "radius", "mass", "t", "p")


@dataclass(frozen=True)
class ExtraForce:
    """One extra force term: ``name`` (for messages and ``set``), ``func`` (a ``@ti.func`` with
    the arguments of :data:`ARGUMENTS`), ``params`` {name: float or list of floats}."""

    name: str
    func: object
    params: dict = field(default_factory=dict)

    def __post_init__(self):
        check_force_function(self.func, self.name)
        object.__setattr__(self, "params", check_params(self.params, self.name))

    @property
    def structure(self) -> tuple:
        """What the compiled kernels depend on: the function and the parameters' names and sizes."""
        return (self.func, tuple((k, _size(v)) for k, v in self.params.items()))


def check_force_function(func, name: str) -> None:
    """InputError unless ``func`` is a ``@ti.func`` taking the 8 arguments of :data:`ARGUMENTS`."""
    if not getattr(func, "_is_taichi_function", False):
        raise InputError(f"{name}: an extra force must be a @ti.func "
                         f"f({', '.join(ARGUMENTS)}) -> (force, torque), got {type(func).__name__}")
    py = getattr(getattr(func, "func", None), "func", None)
    if py is None:
        return
    params = list(inspect.signature(py).parameters.values())
    positional = [q for q in params if q.kind in (q.POSITIONAL_ONLY, q.POSITIONAL_OR_KEYWORD)]
    if len(positional) != len(ARGUMENTS) or len(params) != len(positional):
        raise InputError(f"{name}: an extra force takes {len(ARGUMENTS)} arguments ({', '.join(ARGUMENTS)}), "
                         f"{py.__name__} takes {len(params)} ({', '.join(q.name for q in params)})")


def _size(value) -> int:
    return 0 if isinstance(value, float) else len(value)


def check_params(params, name: str) -> dict:
    """params as {str: float or list of floats}; InputError naming the bad one."""
    if not isinstance(params, dict):
        raise InputError(f"{name}: params must be a table of numbers, got {params!r}")
    out = {}
    for key, value in params.items():
        if not isinstance(key, str) or not key.isidentifier():
            raise InputError(f"{name}: parameter name {key!r} is not an identifier")
        if isinstance(value, (list, tuple)):
            if not 1 <= len(value) <= 4 or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value):
                raise InputError(f"{name}: parameter {key} must be a number or a list of 1 to 4 numbers, got {value!r}")
            out[key] = [float(v) for v in value]
        elif isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InputError(f"{name}: parameter {key} must be a number or a list of numbers, got {value!r}")
        else:
            out[key] = float(value)
        if not all(math.isfinite(v) for v in (out[key] if isinstance(out[key], list) else [out[key]])):
            raise InputError(f"{name}: parameter {key} must be finite, got {value!r}")
    return out


@ti.data_oriented
class _Term:
    """One compiled term: its function and its parameter field (None without parameters)."""

    def __init__(self, force: ExtraForce):
        self.name = force.name
        self.func = force.func
        members = {k: (ti.f64 if _size(v) == 0 else ti.types.vector(_size(v), ti.f64)) for k, v in force.params.items()}
        self.params = ti.types.struct(**members).field(shape=()) if members else None
        self.has_params = bool(members)
        self.set(**force.params)

    def set(self, **values) -> None:
        for key, value in values.items():
            if self.params is None or key not in self.params.keys:
                raise InputError(f"{self.name}: no parameter {key!r}")
            getattr(self.params, key)[None] = value

    def get(self) -> dict:
        if self.params is None:
            return {}
        out = {}
        for key in self.params.keys:
            v = getattr(self.params, key)[None]
            out[key] = float(v) if isinstance(v, float) else [float(c) for c in v]
        return out

    @ti.func
    def parameters(self):
        if ti.static(self.has_params):
            return self.params[None]
        else:
            return 0.0


@ti.data_oriented
class ExtraForceTerms:
    """The extra force terms of an engine, compiled into its step (empty: no code at all)."""

    def __init__(self, forces=()):
        self.terms = [_Term(f) for f in forces]
        self._probe_value = ti.Vector.field(3, ti.f64, shape=2)

    @property
    def names(self) -> list:
        return [t.name for t in self.terms]

    def _term(self, name: str) -> _Term:
        for t in self.terms:
            if t.name == name:
                return t
        raise InputError(f"no extra force named {name!r} (have: {', '.join(self.names) or 'none'})")

    def set(self, name: str, **values) -> None:
        """Change parameters of the term ``name`` (takes effect at the next step)."""
        self._term(name).set(**values)

    def get(self, name: str) -> dict:
        """The current parameters of the term ``name``."""
        return self._term(name).get()

    @ti.func
    def add(self, state: ti.template(), i, t, f, tau):
        """f, tau plus every term's force and torque on particle i at shaking time t [s]."""
        for k in ti.static(range(len(self.terms))):
            df, dtau = self.terms[k].func(i, state.position[i], state.velocity[i], state.angular_velocity[i],
                                          state.radius[i], state.mass[i], t, self.terms[k].parameters())
            f += df
            tau += dtau
        return f, tau

    @ti.kernel
    def _probe(self, state: ti.template(), k: ti.template()):
        df, dtau = self.terms[k].func(0, state.position[0], state.velocity[0], state.angular_velocity[0],
                                      state.radius[0], state.mass[0], 0.0, self.terms[k].parameters())
        self._probe_value[0] = df
        self._probe_value[1] = dtau

    def check(self, state, specs=None) -> None:
        """Compile each term alone on particle 0 of ``state``: InputError naming the term (and
        its ``specs[name]``) when it does not compile or does not return (vec3, vec3)."""
        for k, term in enumerate(self.terms):
            try:
                self._probe(state, k)
            except Exception as exc:  # Taichi's compilation errors have no common base class
                where = f" {specs[term.name]!r}" if specs and term.name in specs else ""
                first = " ".join(str(exc).strip().splitlines()[-1:]) or type(exc).__name__
                raise InputError(f"{term.name}{where}: the extra force does not compile to (force vec3, torque vec3): "
                                 f"{type(exc).__name__}: {first}") from None
