"""The :class:`Config`: one attribute per section of :mod:`.sections`, the quantities derived
from them, dotted-key access and overrides, and the two ways in: :func:`from_dict` (TOML-style
tables) and :func:`config_from_toml` (TOML text, the one parser of every stored config)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

from ..errors import InputError
from ..model.shaking import KIND_KEYS
from ..model.spheres import sphere_mass
from .parsing import override_hook, section_objects, split_key
from .sections import (
    ALIASES, COMMON_SHAKING_KEYS, DEFAULT_SKIN, Box, Contact, Gravity, Initial, Neighbor, Output, Particles, Run, Settle,
    Shaking, Wall,
)
from .validation import validate
from .writer import config_tables, toml_text


@dataclass
class Config:
    """A fully resolved run description: one attribute per section, and ``base_dir``: the
    directory of the preset it was loaded from ("": the current directory), where the user code
    the preset names (``"module:name"``) is looked up; not a TOML key (kept by :meth:`replace`)."""

    particles: Particles = field(default_factory=Particles)
    box: Box = field(default_factory=Box)
    contact: Contact = field(default_factory=Contact)
    wall: Wall = field(default_factory=Wall)
    gravity: Gravity = field(default_factory=Gravity)
    shaking: Shaking = field(default_factory=Shaking)
    settle: Settle = field(default_factory=Settle)
    neighbor: Neighbor = field(default_factory=Neighbor)
    run: Run = field(default_factory=Run)
    output: Output = field(default_factory=Output)
    initial: Initial = field(default_factory=Initial)
    #: the ``[hooks.NAME]`` tables: name -> :class:`~taichigran.config.sections.Hook`
    hooks: dict = field(default_factory=dict)
    base_dir: str = field(default="", compare=False)

    # ---- derived quantities -------------------------------------------------------------
    @property
    def particle_mass(self) -> float:
        """Mass [kg] of a sphere of the mean diameter."""
        return sphere_mass(0.5 * self.particles.diameter, self.particles.density)

    @property
    def skin(self) -> float:
        """Verlet skin [m]."""
        return self.neighbor.skin if self.neighbor.skin > 0 else DEFAULT_SKIN * self.particles.diameter

    @property
    def gamma(self) -> float | None:
        """Dimensionless peak acceleration Gamma of a built-in motion for |g| at t = 0 (the sine's
        A (2 pi f)^2 / g, :mod:`taichigran.model.shaking`); None where the kind defines none
        (two-frequency, taps, a user class: the engine's ``Simulation.gamma`` asks the motion)."""
        law = self.shaking.law()
        return None if law is None else law.gamma(self.gravity.reference)

    def settling_config(self) -> "Config":
        """The config of the settling phase: this one with settle.xmu and settle.wall_xmu as the
        pair and wall Coulomb ratios where they are set (itself when neither changes one)."""
        st, changes = self.settle, {}
        if st.xmu is not None and st.xmu != self.contact.xmu:
            changes["contact.xmu"] = st.xmu
        if st.wall_xmu is not None and st.wall_xmu != self.wall.xmu:
            changes["wall.xmu"] = st.wall_xmu
        return self.replace(changes) if changes else self

    # ---- conversion ---------------------------------------------------------------------
    def to_dict(self) -> dict:
        """Nested plain dict with TOML key names (``hooks`` only when there are any, with the
        keys each hook sets)."""
        return config_tables(self)

    def to_toml(self) -> str:
        """The resolved config as TOML text (loads back to an equal Config)."""
        return toml_text(self.to_dict())

    def get(self, dotted: str) -> Any:
        section, key = split_key(dotted)
        return getattr(getattr(self, section), ALIASES.get((section, key), key))

    def replace(self, overrides: dict) -> "Config":
        """A copy with dotted-key overrides applied and validated: ``section.key``, or
        ``hooks.NAME.params.KEY`` (and ``hooks.NAME.every``/``at``/``unit``) for a hook of the config."""
        data = self.to_dict()
        for section, key in (("shaking", "kind"), ("gravity", "schedule")):
            new = overrides.get(f"{section}.{key}")
            if new is not None:  # a new kind: only the keys both kinds read carry over
                kept = ()
                if section == "shaking" and isinstance(new, str):
                    reads = COMMON_SHAKING_KEYS if ":" in new else KIND_KEYS.get(new, ())
                    kept = ("duration",) + tuple(k for k in COMMON_SHAKING_KEYS if k in reads)
                data[section] = {k: v for k, v in data[section].items() if k in kept}
        for dotted, value in overrides.items():
            if isinstance(dotted, str) and dotted.split(".", 1)[0] == "hooks":
                override_hook(data.get("hooks", {}), dotted, value)
                continue
            section, key = split_key(dotted)
            data.setdefault(section, {})[key] = value
        cfg = from_dict(data)
        cfg.base_dir = self.base_dir
        return cfg


def from_dict(data: dict) -> Config:
    """Build and validate a Config from nested TOML-style tables."""
    cfg = Config(**section_objects(data))
    validate(cfg)
    return cfg


def config_from_toml(text: str, source: str) -> Config:
    """Parse and validate a TOML document (a preset, a run's ``config.toml``, the config stored in a
    trajectory or checkpoint) into a :class:`Config`. ``source`` names where the text came from in
    the one-line InputError ("malformed TOML in SOURCE: ...")."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"malformed TOML in {source}: {exc}") from None
    return from_dict(data)
