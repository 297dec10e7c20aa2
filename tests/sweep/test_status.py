"""The sweep's live view and --status: member states from the sweep directory, remaining time, ETA."""

import json

from taichigran.sweep.status import counts, eta, headline, member_rows


def member(tmp_path, name, status=None, checkpoint=False):
    d = tmp_path / name
    d.mkdir()
    if status is not None:
        (d / "status.json").write_text(json.dumps(status))
    if checkpoint:
        (d / "checkpoint.h5").write_bytes(b"")
    return {"name": name, "family": "f", "directory": str(d), "estimate": {"settle": 10.0, "shake": 100.0}}


def test_states_remaining_times_and_eta(tmp_path):
    record = {"members": [
        member(tmp_path, "done", {"state": "done", "duration": 0.3}),
        member(tmp_path, "failed", {"state": "failed", "message": "boom"}),
        member(tmp_path, "stopped", {"state": "interrupted", "phase": "shake", "total": 1000, "completed": 250},
               checkpoint=True),
        member(tmp_path, "new"),
        # says running, but no process holds its lock: its worker died, it waits to be run again
        member(tmp_path, "orphan", {"state": "running", "phase": "settle", "total": 0.5, "t": 5.0}),
    ]}
    rows = {r["name"]: r for r in member_rows(record)}
    assert {n: r["state"] for n, r in rows.items()} == {"done": "done", "failed": "failed", "stopped": "interrupted",
                                                          "new": "queued", "orphan": "queued"}
    assert rows["done"]["remaining"] == 0.0 and rows["failed"]["remaining"] == 0.0
    assert rows["stopped"]["remaining"] == 75.0  # 3/4 of its shaking left, at the cost model's speed
    assert rows["new"]["remaining"] == 110.0
    assert rows["orphan"]["remaining"] == 100.0 + 10.0 * 0.5  # half of its settling estimate spent
    assert counts(rows.values())["queued"] == 2
    assert eta(list(rows.values()), slots=3) == max((75.0 + 110.0 + 105.0) / 3, 110.0)
    assert "5 members: 1 done, 0 running, 1 failed, 3 queued" in headline(list(rows.values()), 3)
