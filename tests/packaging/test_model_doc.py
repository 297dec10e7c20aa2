"""docs/model.md states the defaults the config has: every row of its table of constants that
names preset keys gives their default values (and the derived values it quotes are the ones the
code computes)."""

import math
import os
import re

import pytest

from taichigran.config import Config
from taichigran.model.stability import contact_time, spring_limits

MODEL = os.path.join(os.path.dirname(__file__), "..", "..", "docs", "model.md")


def table_rows():
    """(keys, default text) of each table row of section 1 whose second cell names preset keys."""
    with open(MODEL, encoding="utf-8") as fh:
        text = fh.read()
    section = text.split("## 1.", 1)[1].split("\n## 2.", 1)[0]
    rows = []
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 4 and cells[1].startswith("`"):
            rows.append((re.findall(r"`([a-z_]+\.[a-z_]+)`", cells[1]), cells[2]))
    return rows


def test_the_table_names_the_defaults():
    cfg = Config()
    rows = table_rows()
    assert len(rows) >= 18
    checked = 0
    for keys, default in rows:
        values = [v.strip() for v in re.sub(r"\(.*?\)", "", default).split(",")]
        for key, value in zip(keys, values):
            actual = cfg.get(key)
            if isinstance(actual, list):
                assert [float(v) for v in re.findall(r"[-0-9.e]+", default)] == actual, key
            elif isinstance(actual, str):
                assert value.strip("`") == actual, key
            else:
                assert float(value) == actual, key
            checked += 1
    assert checked >= 24


def test_the_derived_values_it_quotes():
    cfg = Config()
    assert f"{cfg.particle_mass:.4g}" == "2.299e-09"
    assert f"{contact_time(cfg):.3g}" == "1.83e-05"
    assert f"{math.pi / math.sqrt(cfg.wall.kn / cfg.particle_mass):.3g}" == "1.58e-05"
    frictional = cfg.replace({"contact.xmu": 0.1, "wall.xmu": 0.1})
    limits = spring_limits(frictional)
    assert [f"{limits[k]:.3g}" for k in ("pair normal", "wall normal", "pair tangential", "wall tangential")] == \
        ["1.13e-05", "9.59e-06", "1.49e-05", "4.61e-07"]
    gammas = [cfg.replace({"shaking.amplitude": a}).gamma for a in (1e-5, 2e-5, 3e-5)]
    assert [round(g, 2) for g in gammas] == pytest.approx([0.40, 0.80, 1.21])


#: how the model was cited before docs/model.md: a file outside the repository (spelled in pieces,
#: so that this file does not match itself)
OUTSIDE = ("MODEL" + ".md", "shared" + " folder", "../" + "shared", "shared" + "/paper", "/work" + "/")


def test_no_file_points_outside_the_repository():
    root = os.path.join(os.path.dirname(__file__), "..", "..")
    hits = []
    for folder in ("taichigran", "docs", "apps", "tests", "presets", ".ci"):
        for base, _, names in os.walk(os.path.join(root, folder)):
            for name in names:
                if name.endswith((".py", ".md", ".toml", ".txt")) or name == "run":
                    path = os.path.join(base, name)
                    text = open(path, encoding="utf-8", errors="replace").read()
                    hits += [f"{os.path.relpath(path, root)}: {w}" for w in OUTSIDE if w in text]
    for name in ("README.md", "pyproject.toml", "setup.py", "CITATION.cff"):
        text = open(os.path.join(root, name), encoding="utf-8").read()
        hits += [f"{name}: {w}" for w in OUTSIDE if w in text]
    assert hits == []
