"""The package's metadata agrees with itself: one version (``taichigran.__version__``, which the
pyproject, ``taichigran --version`` and CITATION.cff follow), the MIT licence the pyproject
states, and the Python versions the README states."""

import os
import re

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

import pytest
import yaml  # pyyaml, which dask (the test extra) requires

import taichigran
from taichigran.cli import main

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")


def read(name):
    with open(os.path.join(ROOT, name), encoding="utf-8") as fh:
        return fh.read()


PYPROJECT = tomllib.loads(read("pyproject.toml"))


def test_the_version_has_one_source():
    project = PYPROJECT["project"]
    assert "version" not in project and "version" in project["dynamic"]
    assert PYPROJECT["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "taichigran.__version__"}
    assert re.fullmatch(r"\d+\.\d+\.\d+", taichigran.__version__)
    assert str(yaml.safe_load(read("CITATION.cff"))["version"]) == taichigran.__version__


def test_version_option(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"taichigran {taichigran.__version__}"


def test_licence_is_the_mit_licence_the_pyproject_names():
    assert PYPROJECT["project"]["license"] == {"text": "MIT"}
    text = read("LICENSE")
    assert text.startswith("MIT License") and "Permission is hereby granted, free of charge" in text
    citation = yaml.safe_load(read("CITATION.cff"))
    assert citation["license"] == "MIT" and citation["cff-version"] == "1.2.0"


def test_citation_names_the_source_paper():
    citation = yaml.safe_load(read("CITATION.cff"))
    paper = citation["references"][0]
    assert paper["title"] == "A Vibrated Compacting Granular System: A DEM Light Scattering Comparison"
    assert [a["family-names"] for a in paper["authors"]] == ["Heitmeier", "Gabriel"]


def test_readme_states_the_python_versions_of_the_pyproject():
    low, high = re.fullmatch(r">=3\.(\d+),<3\.(\d+)", PYPROJECT["project"]["requires-python"]).groups()
    stated = re.search(r"Python 3\.(\d+)-3\.(\d+)", read("README.md")).groups()
    assert (int(stated[0]), int(stated[1]) + 1) == (int(low), int(high))
