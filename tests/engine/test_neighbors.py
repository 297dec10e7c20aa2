"""The Verlet list: complete at every step, rebuilt relative to the moving container."""

import numpy as np

from taichigran import Simulation
from support.engine_cases import small_config


def listed_pairs(sim) -> set:
    partner, count = sim.nlist.rows(sim.nlist.partner), sim.nlist.count.to_numpy()
    return {(i, int(j)) for i in range(sim.n) for j in partner[i, : count[i]]}


def touching_pairs(sim) -> set:
    s = sim.get_state()
    x, r = s["position"], s["radius"]
    d = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=2)
    i, j = np.nonzero((d < r[:, None] + r[None, :]) & ~np.eye(len(r), dtype=bool))
    return set(zip(i.tolist(), j.tolist()))


def test_list_follows_the_container_and_misses_no_contact():
    """Two frictional layers (the upper one in the hollows of the lower, which fills the floor) on a
    box shaken at Gamma = 0.3 move with it by 1.5 A = 45 um, many skins: rebuilding on the
    displacement in the lab frame would rebuild at every skin/2 of container travel; relative to
    the container the list needs almost no rebuild. Every touching pair is listed at every check."""
    d = 1.4e-4
    n_low, n_up = 36, 25
    cfg = small_config(**{"particles.count": n_low + n_up, "box.size": [6 * d, 6 * d, 1e-3], "run.dt": 1e-6,
                          "shaking.amplitude": 3e-5, "shaking.frequency": 50.0, "shaking.phase": 0.5 * np.pi,
                          "contact.xmu": 0.3})  # the container starts at rest, at +A
    sim = Simulation(cfg)
    a = d  # the lower layer fills the floor, its spheres touching (at zero force) and the side walls
    g = (np.arange(6) + 0.5) * a
    x, y = np.meshgrid(g, g)
    low = np.column_stack([x.ravel(), y.ravel(), np.full(n_low, 3e-5 + 0.5 * d)])  # on the floor at w(0) = A
    h = np.sqrt(d * d - 0.5 * a * a)  # a sphere in a hollow touches its four below
    x, y = np.meshgrid(g[:-1] + 0.5 * a, g[:-1] + 0.5 * a)
    up = np.column_stack([x.ravel(), y.ravel(), np.full(n_up, 3e-5 + 0.5 * d + h)])
    sim.set_state(position=np.vstack([low, up]), radius=np.full(n_low + n_up, 0.5 * d),
                  velocity=np.zeros((n_low + n_up, 3)))
    sim.start_shaking()
    offsets = []
    for _ in range(60):  # 6000 steps, 0.3 periods: the container travels from +A down past -A/2
        sim.step(100)
        offsets.append(sim.container_offset())
        contacts = touching_pairs(sim)
        assert len(contacts) >= 40 and contacts <= listed_pairs(sim)
    lab_frame_rebuilds = (max(offsets) - min(offsets)) / (0.5 * cfg.skin)
    assert lab_frame_rebuilds > 12
    z = sim.get_state()["position"][:, 2] - sim.container_offset()
    assert np.all(np.abs(z[:n_low] - 0.5 * d) < 0.01 * d)  # the bed stayed on the floor
    assert 0 < sim.nlist.rebuilds <= 4


def test_rows_reaching_past_the_primary_slots(monkeypatch):
    """The slot fields of large systems keep each row's first `primary` slots in one block and
    the rest in another: with a primary block of 1 slot many rows of the frictional pile reach
    into the second block, and its rows, histories and trajectory, through a reorder of the rows
    and a checkpoint, are bitwise those of the one block that small systems keep."""
    from support.engine_cases import frictional_pile
    from taichigran.engine import neighbors

    d = frictional_pile().cfg.particles.diameter
    over = {"neighbor.skin": 0.1 * d}
    ref = frictional_pile(**over)
    ref.step(3000)
    monkeypatch.setattr(neighbors, "PRIMARY_SLOTS", 1)
    monkeypatch.setattr(neighbors, "TWO_BLOCKS_FROM", 0)  # the pile is small: one block by default
    narrow = frictional_pile(**over)
    nl = narrow.nlist
    assert nl.primary == 1 and ref.nlist.primary == ref.nlist.capacity
    flat = nl.slot_indices()
    assert np.array_equal(np.sort(flat.ravel()), np.arange(nl.n * nl.capacity))  # one field entry per slot
    narrow.step(3000)
    count = nl.count.to_numpy()
    assert np.mean(count > nl.primary) > 0.1 and count.max() > 3  # rows reach past the primary block
    listed = np.arange(nl.capacity)[None, :] < count[:, None]
    for f in ("partner", "shear_history"):
        a, b = ref.nlist.rows(getattr(ref.nlist, f)), nl.rows(getattr(nl, f))
        assert np.array_equal(a[listed], b[listed]), f
    assert np.abs(nl.rows(nl.shear_history)[listed]).max() > 0
    for name in ("position", "velocity", "angular_velocity"):
        assert np.array_equal(ref.get_state()[name], narrow.get_state()[name]), name

    # a reorder of the rows (a random permutation: ownerships flip) and a checkpoint round trip
    from taichigran.engine import simulation

    perm = np.random.default_rng(1).permutation(ref.n)
    monkeypatch.setattr(simulation, "engine_order", lambda position, radius: perm)
    for sim in (ref, narrow):
        sim.reorder()
        sim.step(1000)
    resumed = frictional_pile(**over)
    assert resumed.nlist.primary == 1
    resumed.set_checkpoint(narrow.get_checkpoint())
    for sim in (ref, narrow, resumed):
        sim.step(500)
    for name in ("position", "velocity", "angular_velocity"):
        assert np.array_equal(ref.get_state()[name], narrow.get_state()[name]), name
        assert np.array_equal(ref.get_state()[name], resumed.get_state()[name]), name
