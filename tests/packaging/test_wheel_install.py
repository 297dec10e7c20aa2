"""A regular install works anywhere: the wheel built from this tree, installed into a fresh
virtual environment, run from an empty directory.

The wheel is built once per session (offline: ``pip wheel --no-build-isolation`` from a copy of
the files a build reads) and installed with ``--no-deps --no-index`` into a virtual environment
that sees this interpreter's site-packages for taichi, numpy and the rest, so nothing is
downloaded; the checks run the environment's own ``taichigran`` with the repository neither on
the path nor the current directory. They cover what a user of the installed package meets:
``taichigran presets`` and ``info quick``, a tiny ``run``, ``presets --copy DIR``, the bundled
sweep files and the copies resolving their base presets, the examples in apps/examples/ and the
docs' scripts that the README cites, and the one-line error, saying how to get the presets,
for a path that holds none.
"""

import glob
import json
import os
import re
import shutil
import subprocess
import sys

import pytest

from support.optional import require

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
#: what a build of the package reads
BUILD_INPUTS = ("pyproject.toml", "setup.py", "README.md", "LICENSE", "taichigran", "presets")
#: the docs' scripts the README cites
CITED_SCRIPTS = ("dt_convergence.py", "study_claims.py", "lammps_sediment.py", "shaken_side_by_side.py")
#: a tiny run of the bundled quick preset (60 spheres, 2 ms of shaking, one thread)
TINY = ["--set", "particles.count=60", "--set", "box.size=[0.0008, 0.0008, 0.0008]", "--set", "run.threads=1",
        "--set", "shaking.duration=0.002", "--set", "output.frame_interval=0.0005",
        "--set", "output.observable_interval=0.0005", "--set", "settle.max_time=0.2"]


def can_build_wheels() -> bool:
    """setuptools >= 70.1 builds wheels itself; an older one needs the wheel package."""
    import importlib.util

    import setuptools

    major, minor = (int(v) for v in setuptools.__version__.split(".")[:2])
    return (major, minor) >= (70, 1) or importlib.util.find_spec("wheel") is not None


class Installed:
    """The virtual environment with the wheel installed, and an empty directory to run in."""

    def __init__(self, venv, wheel, empty):
        self.venv, self.wheel, self.empty = venv, wheel, empty
        self.python = os.path.join(venv, "bin", "python")
        self.command = os.path.join(venv, "bin", "taichigran")
        self.env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}

    def run(self, *args, cwd=None, timeout=300):
        """``taichigran ARGS`` of the environment, in ``cwd`` (default the empty directory)."""
        return subprocess.run([self.command, *map(str, args)], cwd=cwd or self.empty, env=self.env,
                              capture_output=True, text=True, timeout=timeout)

    def python_json(self, code, *args, cwd=None):
        """Run ``code`` with the environment's python (``sys.argv[1:]`` = args); its stdout as JSON."""
        proc = subprocess.run([self.python, "-c", code, *map(str, args)], cwd=cwd or self.empty, env=self.env,
                              capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr[-3000:]
        return json.loads(proc.stdout.strip().splitlines()[-1])


def _check(proc):
    assert proc.returncode == 0, (proc.stdout[-2000:], proc.stderr[-3000:])
    return proc


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    if not can_build_wheels():
        require("wheel")  # skips outside CI; in CI (the test extra) it must be there
    base = tmp_path_factory.mktemp("wheel-install")
    source, dist, venv, empty = (base / name for name in ("source", "dist", "venv", "empty"))
    source.mkdir()
    empty.mkdir()
    for name in BUILD_INPUTS:
        path = os.path.join(ROOT, name)
        if os.path.isdir(path):
            shutil.copytree(path, source / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        else:
            shutil.copy2(path, source / name)
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "--no-input"]
    _check(subprocess.run([*pip, "wheel", "--no-build-isolation", "--no-deps", "--no-index", "-w", str(dist),
                           str(source)], capture_output=True, text=True, timeout=600))
    wheels = glob.glob(str(dist / "taichigran-*.whl"))
    assert len(wheels) == 1, wheels
    _check(subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", str(venv)],
                          capture_output=True, text=True, timeout=300))
    inst = Installed(str(venv), wheels[0], str(empty))
    _check(subprocess.run([inst.python, "-m", "pip", "--disable-pip-version-check", "install", "--no-deps",
                           "--no-index", "--ignore-installed", wheels[0]],
                          env=inst.env, capture_output=True, text=True, timeout=600))
    return inst


def test_the_wheel_carries_the_presets_and_its_metadata(installed):
    import zipfile

    import taichigran

    names = zipfile.ZipFile(installed.wheel).namelist()
    bundled = sorted(os.path.basename(p) for p in glob.glob(os.path.join(ROOT, "presets", "*.toml")))
    assert sorted(n.split("/")[-1] for n in names if n.startswith("taichigran/presets/")) == bundled
    assert not any(n.startswith(("presets/", "tests/", "docs/", "apps/")) for n in names)
    assert f"taichigran-{taichigran.__version__}.dist-info/LICENSE" in names
    where = installed.python_json(
        "import json, importlib.metadata as m, taichigran; from taichigran.config import presets_dir; "
        "print(json.dumps([taichigran.__file__, presets_dir(), m.version('taichigran'), taichigran.__version__]))")
    site = os.path.realpath(installed.venv)
    assert os.path.realpath(where[0]).startswith(site) and os.path.realpath(where[1]).startswith(site)
    assert where[1].endswith(os.path.join("taichigran", "presets"))
    assert where[2] == where[3] == taichigran.__version__
    assert _check(installed.run("--version")).stdout.strip() == f"taichigran {taichigran.__version__}"


def test_presets_and_info_from_an_empty_directory(installed):
    out = _check(installed.run("presets")).stdout
    for name in ("quick", "paper-friction", "reduced-frictionless"):
        assert name in out
    assert "site-packages" in out and "taichigran presets --copy DIR" in out
    out = _check(installed.run("info", "quick")).stdout
    assert "[particles]" in out and "stability limit" in out


def test_a_tiny_run_from_an_empty_directory(installed):
    proc = _check(installed.run("run", "quick", *TINY, "--no-analyze", "--quiet", timeout=900))
    run = os.path.join(installed.empty, "runs", "quick")
    assert os.path.isfile(os.path.join(run, "trajectory.h5")) and os.path.isfile(os.path.join(run, "checkpoint.h5"))
    log = open(os.path.join(run, "log.txt")).read()
    assert "done: 2000 shaking steps" in log and "final packing fraction" in log, proc.stderr[-2000:]


SWEEP_MEMBERS = """
import json, sys
from taichigran.config import is_sweep_file, presets_dir
from taichigran.sweep.spec import load_sweep
out = {}
for name in sys.argv[1:]:
    sweep = load_sweep(name, out_dir="unused")
    out[name] = [[m.name, m.base, m.error] for m in sweep.members]
print(json.dumps(out))
"""


def test_bundled_sweep_files_and_copies_resolve_their_base_presets(installed, tmp_path):
    bundled = [os.path.splitext(os.path.basename(p))[0] for p in glob.glob(os.path.join(ROOT, "presets", "*.toml"))
               if re.search(r"^\[\[family\]\]", open(p).read(), re.M)]
    assert len(bundled) >= 4
    packaged = os.path.join("site-packages", "taichigran", "presets")
    for name, members in installed.python_json(SWEEP_MEMBERS, *bundled).items():
        assert members, name
        for member, base, error in members:
            assert error is None, (name, member, error)
            assert packaged in base, (name, member, base)
    copies = tmp_path / "my-presets"
    out = _check(installed.run("presets", "--copy", copies)).stdout
    assert f"to {copies}" in out and (copies / "quick.toml").is_file()
    assert sorted(os.listdir(copies)) == sorted(os.path.basename(p) for p in glob.glob(os.path.join(ROOT, "presets", "*.toml")))
    copied = [str(copies / "sweep-quick.toml"), str(copies / "study-compaction.toml")]
    for name, members in installed.python_json(SWEEP_MEMBERS, *copied).items():
        for member, base, error in members:
            assert error is None and os.path.dirname(base) == str(copies), (name, member, base, error)
    _check(installed.run("info", copies / "quick.toml"))
    again = installed.run("presets", "--copy", copies)  # nothing is overwritten
    assert again.returncode == 2 and "nothing copied" in again.stderr and len(again.stderr.strip().splitlines()) == 1


def test_a_path_without_a_preset_says_how_to_get_them(installed):
    for args, needles in ((("run", "presets/quick.toml"), ("'quick' is named without a folder: quick",)),
                          (("info", "apps/examples/drag.toml"), ("source tree",)),
                          (("sweep", "presets/study-compaction.toml"), ("named without a folder: study-compaction",))):
        proc = installed.run(*args)
        assert proc.returncode == 2, (args, proc.stderr)
        line = proc.stderr.strip()
        assert len(line.splitlines()) == 1 and "not found" in line and "taichigran presets --copy DIR" in line, line
        for needle in needles:
            assert needle in line, line


INFO_EACH = """
import contextlib, io, json, sys
from taichigran.cli import main
codes = {}
for path in sys.argv[1:]:
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()) as err:
        codes[path] = [main(["info", path]), err.getvalue()]
print(json.dumps(codes))
"""

#: each (kind, target) of sys.argv[1:] (pairs) read as taichigran KIND would read it, nothing run:
#: null where it resolves, else the one-line error
RESOLVE = """
import json, sys
from taichigran.config import load_preset
from taichigran.errors import InputError
from taichigran.sweep.spec import load_sweep
out = []
for kind, target in zip(sys.argv[1::2], sys.argv[2::2]):
    try:
        if kind == "sweep":
            errors = [m.error for m in load_sweep(target, out_dir="unused").members if m.error]
            out.append(errors[0] if errors else None)
        else:
            load_preset(target)
            out.append(None)
    except InputError as exc:
        out.append(str(exc))
print(json.dumps(out))
"""


def test_the_examples_and_the_cited_scripts_work_with_the_installed_package(installed):
    examples = sorted(glob.glob(os.path.join(ROOT, "apps", "examples", "*.toml")))
    assert len(examples) >= 5
    for path, (code, err) in installed.python_json(INFO_EACH, *examples).items():
        assert code == 0, (path, err)
    readme = open(os.path.join(ROOT, "README.md")).read()
    commands = []
    for script in CITED_SCRIPTS:
        assert f"docs/{script}" in readme, script
        path = os.path.join(ROOT, "docs", script)
        text = open(path).read()
        if "argparse" in text:  # it starts, importing what it needs from the installed package
            proc = subprocess.run([installed.python, path, "--help"], cwd=installed.empty, env=installed.env,
                                  capture_output=True, text=True, timeout=300)
            assert proc.returncode == 0 and "usage" in proc.stdout, (script, proc.stderr[-2000:])
        commands += re.findall(r"taichigran (sweep|run|info) (\S+)", text.split('"""')[1])
    assert ("sweep", "presets/study-compaction.toml") in commands
    flat = [word for pair in commands for word in pair]
    # from the clone, where the scripts are, every preset and sweep file they name resolves ...
    assert installed.python_json(RESOLVE, *flat, cwd=ROOT) == [None] * len(commands)
    # ... and from elsewhere the error says how to get it
    for (kind, target), error in zip(commands, installed.python_json(RESOLVE, *flat)):
        assert error is None or "taichigran presets --copy DIR" in error, (kind, target, error)
