"""Progress on the command line: on a terminal a run shows its phases ("compiling kernels"
first), the analysis and the export their bars; piped into a file or a test, the same commands
print their ordinary lines and no progress display at all."""

import os
import pty
import re
import subprocess
import sys
import threading

from support.tiny_run import write_tiny
from taichigran.ui import COMPILING

BAR_MARKS = ("━", "ETA", COMPILING, "\x1b[")


def _on_terminal(argv, cwd) -> tuple[int, str]:
    """Run ``python -m taichigran.cli ARGV`` with stderr on a pseudo-terminal; (exit code, what it drew)."""
    master, slave = pty.openpty()
    env = dict(os.environ, COLUMNS="200", LINES="40")
    proc = subprocess.Popen([sys.executable, "-m", "taichigran.cli", *map(str, argv)], cwd=cwd, env=env,
                            stdout=subprocess.DEVNULL, stderr=slave, stdin=subprocess.DEVNULL)
    os.close(slave)
    chunks = []

    def read():
        while True:
            try:
                data = os.read(master, 65536)
            except OSError:  # EIO: the child closed the terminal
                return
            if not data:
                return
            chunks.append(data)

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    code = proc.wait(timeout=600)
    reader.join(timeout=30)
    os.close(master)
    return code, b"".join(chunks).decode("utf-8", "replace")


def _piped(argv, cwd) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "taichigran.cli", *map(str, argv)], cwd=cwd, capture_output=True,
                          text=True, timeout=600)


def test_on_a_terminal_the_run_analysis_and_export_show_progress(tmp_path):
    preset = write_tiny(tmp_path)
    code, drawn = _on_terminal(["run", preset, "--out", tmp_path / "run", "--set", "output.analyze=true"], tmp_path)
    assert code == 0, drawn
    plain = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", drawn)
    for text in ("insert", "settle", COMPILING, "shake", "ETA", "reading runs", "figures"):
        assert text in plain, text
    assert re.search(r"figures .*━+ +\d+/\d+", plain)
    code, drawn = _on_terminal(["export", tmp_path / "run", "--format", "xyz"], tmp_path)
    assert code == 0 and "exporting (xyz)" in drawn and "5/5" in drawn


def test_piped_commands_print_no_progress_display(tmp_path):
    preset = write_tiny(tmp_path)
    run = tmp_path / "run"
    commands = [
        ["run", preset, "--out", run],
        ["resume", run],  # complete already: says so
        ["analyze", run, "--out", tmp_path / "again", "--figures", "phi,msd"],
        ["export", run, "--format", "lammps-dump"],
        ["render", run, "--video", tmp_path / "v.gif", "--size", "64x48", "--backend", "raster"],
    ]
    for argv in commands:
        proc = _piped(argv, tmp_path)
        assert proc.returncode == 0, proc.stderr
        for mark in BAR_MARKS:
            assert mark not in proc.stdout and mark not in proc.stderr, (argv[0], mark, proc.stderr)
    assert (tmp_path / "v.gif").exists() and (tmp_path / "again" / "summary.json").exists()
