"""The paths of user code a preset names (``"module:name"``, :mod:`taichigran.scripting.loader`
says how they are looked up): a ``.py`` file named relative to the preset's directory is
rewritten with its absolute path (:func:`with_absolute_code_paths`), so that a run's stored
config finds it wherever the run is resumed from. Nothing here imports the user's code."""

from __future__ import annotations

import dataclasses
import os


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
