"""The progress helpers of taichigran.ui: a bar with its count and ETA, a spinner with
the elapsed time, the run's line with its "compiling kernels" note, and nothing at all when
quiet or when stderr is not a terminal."""

import sys

from rich.console import Console

from taichigran.ui import COMPILING, Progress, progress_bar, progress_console, track


def recording():
    return Console(record=True, width=160, force_terminal=True)


class Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def test_bar_reports_fraction_elapsed_and_eta():
    console, clock = recording(), Clock()
    with progress_bar("rendering", total=10, console=console, clock=clock) as bar:
        for _ in range(4):
            clock.now += 1.0  # one frame a second: 6 s left after 4 of 10
            bar.advance()
    text = console.export_text()
    assert "rendering" in text and "4/10" in text
    assert "0:00:04 ETA 0:00:06" in text


def test_track_counts_items_and_yields_them_all():
    console, clock = recording(), Clock()
    seen = []
    for item in track(["a", "b", "c"], "figures", console=console, clock=clock):
        clock.now += 2.0
        seen.append(item)
    assert seen == ["a", "b", "c"]
    text = console.export_text()
    assert "figures" in text and "3/3" in text


def test_without_a_total_a_spinner_with_the_elapsed_time():
    console, clock = recording(), Clock()
    with progress_bar("starting", console=console, clock=clock) as bar:
        clock.now = 75.0
        bar.describe("still starting")
    text = console.export_text()
    assert "still starting" in text and "0:01:15" in text
    assert "ETA" not in text and "/" not in text  # no fraction to show


def test_run_line_says_compiling_until_its_first_update():
    console = recording()
    progress = Progress(console=console)
    progress.start("settle", total=0.5, note=COMPILING)
    progress._progress.refresh()
    assert COMPILING in console.export_text(clear=False)
    progress.update(0.25, 0.25)
    progress.stop()
    final = console.export_text()
    assert COMPILING not in final.split("t = 0.2500 s", 1)[1]
    assert "settle" in final and "ETA" in final


def test_quiet_or_no_terminal_draws_nothing(capsys):
    assert not sys.stderr.isatty()  # pytest captures stderr
    assert progress_console() is None and progress_console(quiet=True, console=recording()) is None
    assert list(track(range(3), "frames")) == [0, 1, 2]
    with progress_bar("frames", total=3) as bar:
        bar.advance()
        bar.describe("more frames")
    run_line = Progress()
    assert not run_line.enabled
    run_line.start("shake", total=10, note=COMPILING)
    run_line.update(5, 0.1, rate=100.0, phi=0.6)
    run_line.stop()
    out, err = capsys.readouterr()
    assert out == "" and err == ""
