"""What a sweep tells its user: the live view while it runs, and ``taichigran sweep --status``.

Both read the same things: the sweep record (``sweep.json``: members and their cost estimates
from the cost model of ``taichigran info``) and each member's ``status.json`` and lock. The ETA
is the estimated wall time still ahead of the unfinished members (a shaking member's from its
own speed), shared among the members that run at once.
"""

from __future__ import annotations

import sys
import time

from ..ui import format_seconds
from . import layout

STATE_ORDER = ("running", "failed", "interrupted", "queued", "done")
STATE_STYLE = {"running": "bold cyan", "failed": "bold red", "interrupted": "yellow", "queued": "dim", "done": "green"}
MAX_ROWS = 40


def estimate(cfg) -> dict:
    """{"settle", "shake"}: estimated wall seconds of a member (taichigran.run.plan's cost model)."""
    from ..run.plan import Plan

    try:
        wall = Plan.from_config(cfg).wall_time_estimate()
    except Exception:  # noqa: BLE001 - an estimate is never worth a failure
        return {"settle": None, "shake": None}
    return {"settle": wall["settle"], "shake": wall["shake"]}


def member_rows(record: dict) -> list:
    """One dict per member: name, state (running, failed, interrupted, queued, done), phase,
    t and duration [s] of simulated shaking (settling time in the settle phase), packing
    fraction phi, remaining [s] (estimated wall time left), message, log."""
    rows = []
    for m in record.get("members", []):
        d = m["directory"]
        st = layout.read_status(d)
        state = layout.member_state(d)
        if state in ("resumable", "new"):
            state = "interrupted" if st.get("state") == "interrupted" else "queued"
        rows.append({
            "name": m["name"], "family": m["family"], "state": state, "phase": st.get("phase"),
            "t": st.get("t"), "duration": st.get("duration"), "phi": st.get("phi"),
            "remaining": _remaining(state, st, m.get("estimate") or {}), "message": st.get("message", ""),
            "log": f"{d}/{layout.MEMBER_LOG}",
        })
    return rows


def _remaining(state: str, st: dict, est: dict):
    settle, shake = est.get("settle"), est.get("shake")
    if state in ("done", "failed") or settle is None or shake is None:
        return 0.0 if state in ("done", "failed") else None
    phase = st.get("phase")
    if phase == "shake" and st.get("total"):
        left = max(0.0, float(st["total"]) - float(st.get("completed", 0)))
        if state == "running" and st.get("rate"):
            return left / float(st["rate"])  # the member's own speed
        return shake * left / float(st["total"])
    if phase == "settle" and st.get("total"):
        return shake + settle * max(0.1, 1.0 - float(st.get("t") or 0) / max(settle, 1e-9))
    return settle + shake


def counts(rows) -> dict:
    return {s: sum(1 for r in rows if r["state"] == s) for s in STATE_ORDER}


def eta(rows, slots: int | None) -> float | None:
    """Estimated wall seconds until every member is done (None: no estimate)."""
    left = [r["remaining"] for r in rows if r["state"] not in ("done", "failed")]
    if any(x is None for x in left):
        return None
    if not left:
        return 0.0
    per_slot = sum(left) / max(1, min(slots or len(left), len(left)))
    return max(per_slot, max(left))


def _simulated(r) -> str:
    if r["state"] == "done" and r["duration"] is not None:
        return f"{r['duration']:g} s"
    if r["t"] is None:
        return "-"
    if r["phase"] == "shake" and r["duration"]:
        return f"{r['t']:.4g} / {r['duration']:g} s"
    return f"{r['phase']} {r['t']:.3g} s"


def table(rows, title: str):
    """A rich Table of the members, the running and failed ones first (at most MAX_ROWS)."""
    from rich.table import Table

    t = Table(title=title, title_justify="left", show_edge=False)
    width = max((len(r["name"]) for r in rows), default=6)
    for col, kw in (("member", {"style": "bold", "no_wrap": True, "min_width": width}), ("state", {}), ("simulated", {"justify": "right", "no_wrap": True}),
                    ("phi", {"justify": "right"}), ("left", {"justify": "right"}), ("note", {"overflow": "fold"})):
        t.add_column(col, **kw)
    ordered = sorted(rows, key=lambda r: STATE_ORDER.index(r["state"]))
    for r in ordered[:MAX_ROWS]:
        note = f"{r['message']} (log: {r['log']})" if r["state"] == "failed" else ""
        phi = f"{r['phi']:.4f}" if isinstance(r["phi"], (int, float)) else "-"
        t.add_row(r["name"], f"[{STATE_STYLE[r['state']]}]{r['state']}[/]", _simulated(r), phi,
                  format_seconds(r["remaining"]) if r["state"] not in ("done", "failed") else "", note)
    if len(ordered) > MAX_ROWS:
        t.add_row(f"... {len(ordered) - MAX_ROWS} more", "", "", "", "", "")
    return t


def headline(rows, slots, dashboard=None) -> str:
    c = counts(rows)
    text = (f"{len(rows)} members: {c['done']} done, {c['running']} running, {c['failed']} failed, "
            f"{c['queued'] + c['interrupted']} queued; ETA {format_seconds(eta(rows, slots))}")
    if dashboard:
        text += f"; Dask dashboard {dashboard}"
    return text


def print_status(sweep_dir) -> int:
    """``taichigran sweep --status DIR``: the table once; exit code 0."""
    from rich.console import Console

    record = layout.read_record(sweep_dir)
    rows = member_rows(record)
    console = Console(width=max(120, Console().width))
    console.print(table(rows, title=f"sweep {sweep_dir}" + (f": {record['description']}" if record.get("description") else "")))
    console.print(headline(rows, slots=max(1, counts(rows)["running"])), highlight=False)
    return 0


class LiveView:
    """The live view of a running sweep (rich Live on a terminal; on anything else one line per
    member as it ends, and the headline every ``plain_every`` seconds)."""

    def __init__(self, record: dict, slots, dashboard=None, plain_every: float = 60.0):
        self.record, self.slots, self.dashboard = record, slots, dashboard
        self.tty = sys.stderr.isatty()
        self.plain_every = plain_every
        self._live = None
        self._last_plain = time.monotonic()

    def __enter__(self):
        if self.tty:
            from rich.console import Console
            from rich.live import Live

            self._live = Live(self._render(), console=Console(stderr=True), refresh_per_second=2, transient=False)
            self._live.__enter__()
        return self

    def __exit__(self, *exc):
        if self._live is not None:
            self._live.update(self._render())
            self._live.__exit__(*exc)
            self._live = None

    def _render(self):
        from rich.console import Group

        rows = member_rows(self.record)
        return Group(table(rows, title="sweep " + self.record.get("description", "")),
                     headline(rows, self.slots, self.dashboard))

    def tick(self) -> None:
        if self._live is not None:
            self._live.update(self._render())
        elif time.monotonic() - self._last_plain >= self.plain_every:
            self._last_plain = time.monotonic()
            print("sweep: " + headline(member_rows(self.record), self.slots, self.dashboard), file=sys.stderr, flush=True)

    def member_ended(self, result: dict) -> None:
        if self._live is not None:
            return
        line = f"sweep: {result['name']}: {result['state']}"
        if result["state"] != "done":
            line += f": {result['message']} (log: {result['log']})"
        print(line, file=sys.stderr, flush=True)
