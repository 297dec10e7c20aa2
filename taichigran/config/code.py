"""User code a preset names, as ``"module:name"``: where it is looked up, its path made absolute
in a stored config, and the object it names imported (:func:`load`), with where it came from.

``module`` is, in this order of lookup:

1. a path to a ``.py`` file (``"drag.py:air_drag"``, ``"hooks/drag.py:air_drag"``), relative to
   ``base_dir`` (the directory of the preset that names it) unless absolute;
2. a file ``<base_dir>/<module>.py`` (``"drag:air_drag"`` with ``drag.py`` next to the preset);
3. an importable module (``"mypackage.forces:air_drag"``).

``name`` may be dotted (``"module:Class.method"``). Every failure is an :class:`InputError` whose
one line names the spec. A preset's relative files are made absolute when it is loaded
(:func:`with_absolute_code_paths`), so that a run's stored config finds them wherever the run is
resumed from. Only :func:`load` imports anything (the engine's motions and gravity, and
:mod:`taichigran.scripting`'s hooks, call it): this module sits below both.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib
import importlib.util
import os
import sys
from dataclasses import dataclass

from ..errors import InputError


def module_file(module: str, base_dir: str | None) -> str | None:
    """The file a spec's ``module`` part names: a ``.py`` path (relative to ``base_dir``, default
    the current directory, unless absolute), or ``<base_dir>/<module>.py`` where that file exists;
    None for a module to import by name."""
    base = base_dir or os.getcwd()
    if module.endswith(".py"):
        return module if os.path.isabs(module) else os.path.join(base, module)
    candidate = os.path.join(base, *module.split(".")) + ".py"
    return candidate if os.path.isfile(candidate) else None


def absolute_spec(spec: str, base_dir: str | os.PathLike) -> str:
    """``spec`` with its module rewritten as the absolute path of its file when it names a
    ``.py`` file relative to ``base_dir`` (or ``<base_dir>/<module>.py`` exists); other specs
    (importable modules, absolute paths, malformed ones) unchanged. Imports nothing."""
    if not isinstance(spec, str) or spec.count(":") != 1:
        return spec
    module, name = (part.strip() for part in spec.split(":"))
    if not module or not name:
        return spec
    path = module_file(module, os.fspath(base_dir))
    if path is None or os.path.isabs(module) or not os.path.isfile(path):
        return spec
    return f"{os.path.abspath(path)}:{name}"


def with_absolute_code_paths(cfg, base_dir: str):
    """``cfg`` (a :class:`~taichigran.config.document.Config`) with every "module:name" of user
    code that names a file next to the preset (relative to ``base_dir``) rewritten with the
    file's absolute path: the hooks, and ``shaking.kind`` and ``gravity.function`` where those
    are "module:name". Nothing is imported."""
    hooks = {}
    for name, hook in cfg.hooks.items():
        hooks[name] = dataclasses.replace(hook, **{hook.kind: absolute_spec(hook.spec, base_dir)})
    overrides = {}
    for key in ("shaking.kind", "gravity.function"):
        section, attr = key.split(".")
        value = getattr(getattr(cfg, section), attr, None)
        if isinstance(value, str) and ":" in value:
            new = absolute_spec(value, base_dir)
            if new != value:
                overrides[key] = new
    out = cfg.replace(overrides) if overrides else cfg
    if hooks != cfg.hooks:
        out = dataclasses.replace(out, hooks=hooks)
    return out


@dataclass(frozen=True)
class HookSource:
    """Where a loaded object came from: ``spec`` as written, the ``module`` and ``name`` parts,
    ``path`` (absolute path of the module's file, "" when it has none) and ``sha256`` (of that
    file's bytes, "" when it has none)."""

    spec: str
    module: str
    name: str
    path: str
    sha256: str


def _split(spec: str, what: str) -> tuple[str, str]:
    if not isinstance(spec, str) or spec.count(":") != 1:
        raise InputError(f"{what} {spec!r}: expected \"module:name\" (e.g. \"drag.py:air_drag\")")
    module, name = (part.strip() for part in spec.split(":"))
    if not module or not name:
        raise InputError(f"{what} {spec!r}: expected \"module:name\" (e.g. \"drag.py:air_drag\")")
    return module, name


def _import_file(path: str, spec: str, what: str):
    if not os.path.isfile(path):
        raise InputError(f"{what} {spec!r}: no such file {path}")
    digest = hashlib.sha256(os.path.abspath(path).encode()).hexdigest()[:16]
    mod_name = f"taichigran_user_{os.path.splitext(os.path.basename(path))[0]}_{digest}"
    if mod_name in sys.modules:
        return sys.modules[mod_name]
    file_spec = importlib.util.spec_from_file_location(mod_name, path)
    if file_spec is None or file_spec.loader is None:
        raise InputError(f"{what} {spec!r}: {path} is not a Python module")
    mod = importlib.util.module_from_spec(file_spec)
    sys.modules[mod_name] = mod
    try:
        file_spec.loader.exec_module(mod)
    except (Exception, SystemExit) as exc:  # the user's module failed at import: one line, naming it
        del sys.modules[mod_name]
        raise InputError(f"{what} {spec!r}: importing {path} failed: {type(exc).__name__}: {exc}") from None
    return mod


def _import_module(module: str, spec: str, what: str):
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if exc.name and module.startswith(exc.name):
            raise InputError(f"{what} {spec!r}: no module {module!r} (no file {module}.py next to the "
                             "preset, and none on the Python path)") from None
        raise InputError(f"{what} {spec!r}: importing {module} failed: {exc}") from None
    except (Exception, SystemExit) as exc:
        raise InputError(f"{what} {spec!r}: importing {module} failed: {type(exc).__name__}: {exc}") from None


def _file_sha256(path: str) -> str:
    with open(path, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()


def load(spec: str, base_dir: str | os.PathLike | None = None, *, what: str = "hook") -> tuple[object, HookSource]:
    """The object named by ``spec`` ("module:name") and its :class:`HookSource`.

    base_dir: where relative module files are looked up (the preset's directory; default the
    current directory); what: how error messages name the spec (e.g. ``"hooks.drag"``).
    """
    module, name = _split(spec, what)
    base = os.fspath(base_dir) if base_dir is not None else None
    path = module_file(module, base)
    mod = _import_file(path, spec, what) if path else _import_module(module, spec, what)
    obj = mod
    for part in name.split("."):
        if not hasattr(obj, part):
            where = path or module
            raise InputError(f"{what} {spec!r}: {where} has no {name!r}")
        obj = getattr(obj, part)
    file = path or getattr(mod, "__file__", None) or ""
    file = os.path.abspath(file) if file else ""
    return obj, HookSource(spec=spec, module=module, name=name, path=file,
                           sha256=_file_sha256(file) if file and os.path.isfile(file) else "")
