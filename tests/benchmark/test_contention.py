"""The contention bench's parts (taichigran/benchmark/contention.py): its cases, the timed calls
that a finished run stops, the targets read off a result and its table. The whole command, with
its processes, is run in tests/cli/test_bench.py."""

import threading

import pytest

from taichigran.benchmark import contention


def test_the_cases_cover_each_situation_for_each_engine():
    cases = contention.cases(lammps=True, lammps_threads=2)
    assert [(c.situation, c.engine, c.threads, c.copies, c.busy) for c in cases] == [
        ("alone", "taichigran", 0, 1, 0), ("two at once", "taichigran", 0, 2, 0),
        ("beside a busy process", "taichigran", 0, 1, 1),
        ("alone", "taichigran", 1, 1, 0), ("two at once", "taichigran", 1, 2, 0),
        ("beside a busy process", "taichigran", 1, 1, 1),
        ("alone", "LAMMPS", 2, 1, 0), ("two at once", "LAMMPS", 2, 2, 0), ("beside a busy process", "LAMMPS", 2, 1, 1)]
    assert cases[0].label == "taichigran (default threads)" and cases[3].label == "taichigran (run.threads = 1)"
    assert cases[6].label == "LAMMPS (OPENMP, 2 threads)"
    assert len(contention.cases(lammps=False, lammps_threads=2)) == 6


def test_the_timed_steps_go_in_chunks_until_done_or_stopped():
    calls = []
    stop = threading.Event()
    done, seconds = contention._timed(calls.append, 1000, stop)
    assert done == 1000 and calls == [10] * 100 and seconds >= 0
    calls.clear()

    def step(k):  # another run finished during the third call
        calls.append(k)
        if len(calls) == 3:
            stop.set()

    assert contention._timed(step, 1000, stop)[0] == 30 and calls == [10, 10, 10]
    stop.clear()
    calls.clear()
    assert contention._timed(calls.append, 7, stop)[0] == 7 and calls == [1] * 7


def synthetic(rates: dict) -> dict:
    """A measure() result with the given total rates per (situation, engine, threads), two rounds."""
    rows = []
    for (situation, engine, threads), together in rates.items():
        copies = 2 if situation == "two at once" else 1
        label = contention.Case(situation, engine, threads, copies).label
        rows.append({"situation": situation, "engine": engine, "threads": threads, "label": label, "copies": copies,
                     "busy": int(situation.startswith("beside")), "rates": [together / copies] * copies,
                     "together": together, "round_together": [together, together], "workers": [[1], [1]],
                     "changes": [[[(0.5, "CPU workers 2 -> 1 at step 40: ...")]] * copies, [[]] * copies]})
    return {"n": 1500, "xmu": 0.0, "steps": 100, "warmup": 10, "rounds": 2, "rows": rows}


def test_the_targets_are_read_off_a_result():
    result = synthetic({("alone", "taichigran", 0): 10000.0, ("two at once", "taichigran", 0): 9000.0,
                        ("beside a busy process", "taichigran", 0): 6000.0, ("alone", "taichigran", 1): 6600.0,
                        ("two at once", "taichigran", 1): 10000.0, ("beside a busy process", "taichigran", 1): 5000.0,
                        ("alone", "LAMMPS", 2): 4000.0, ("two at once", "LAMMPS", 2): 3000.0,
                        ("beside a busy process", "LAMMPS", 2): 2000.0})
    lines = contention.verdicts(result)
    assert lines[0] == "two default runs at once: together 90 % of one alone (target >= 85 %; per round 90 %, 90 %)"
    assert lines[1].startswith("one default run beside a busy process: 1.20x run.threads = 1 beside it")
    assert lines[2] == "LAMMPS: two at once together 75 % of one alone, beside a busy process 50 %"
    assert lines[3] == ("taichigran (default threads) over LAMMPS: alone 2.50x, two at once 3.00x, "
                        "beside a busy process 3.00x")
    t = contention.table(result, "title")
    assert t.row_count == 9
    cells = [list(col.cells) for col in t.columns]
    assert cells[2][1] == "4,500 and 4,500" and cells[3][1] == "9,000" and cells[4][1] == "0.90"
    assert cells[5][1] == "2: 2 -> 1"


@pytest.mark.parametrize("missing", ["two at once", "beside a busy process"])
def test_a_result_without_a_case_has_no_line_for_its_target(missing):
    rates = {(s, "taichigran", t): 1000.0 for s, _, _ in contention.SITUATIONS for t in (0, 1) if s != missing}
    lines = contention.verdicts(synthetic(rates))
    assert len(lines) == 1 and not any(missing in line for line in lines)
