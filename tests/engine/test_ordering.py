"""The engine's internal particle order (taichigran.engine.ordering): particles handed over in a
random order are kept in spatial order, invisibly (ids round-trip through every output), the
reorders are deterministic (threads, step splits, resume), and change results only at round-off
(against the run without reordering, the numpy reference and LAMMPS)."""

import numpy as np
import pytest

from taichigran import Simulation
from taichigran.engine.ordering import ReorderPolicy, engine_order
from taichigran.io import lammps as lmp_io
from taichigran.io.checkpoint import Checkpoint, load_checkpoint, save_checkpoint

from support.agreement import assert_round_off, state_errors
from support.dem_numpy import ReferenceDEM
from support.engine_cases import frictional_pile
from support.reorder_numpy import PARTICLE_FIELDS, permute_numpy
from support.small_box import small_box

#: reorder small systems, check often: every second check reorders (the first one after a
#: reorder records the reference spread, the next finds it grown by more than a factor 0)
EAGER = ReorderPolicy(check_steps=40, decay=0.0, min_particles=0)
KEYS = ("position", "velocity", "angular_velocity", "orientation", "omega_integral", "omega_abs_integral",
        "radius", "mass", "force", "torque")


def shuffled_pile(workers=None, reordering=True, n=150, seed=5):
    """frictional_pile with its particles handed over again in a random id order (EAGER policy)."""
    sim = frictional_pile(n=n, seed=seed)
    sim.reorder_policy = EAGER
    sim.reordering = reordering
    if workers is not None:
        sim.workers = workers
    s = sim.get_state()
    perm = np.random.default_rng(seed).permutation(n)
    sim.set_state(**{k: s[k][perm] for k in ("position", "velocity", "angular_velocity", "radius", "mass")})
    return sim


def run(sim, chunks):
    for c in chunks:
        sim.step(c)
    return sim.get_state()


def assert_same(a: dict, b: dict):
    for k in KEYS:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


def test_rows_are_put_in_spatial_order_and_ids_round_trip_through_set_and_get_state():
    sim = frictional_pile(n=150, seed=5)
    sim.reorder_policy = EAGER
    s = sim.get_state()
    perm = np.random.default_rng(3).permutation(sim.n)
    given = {k: s[k][perm] for k in ("position", "velocity", "angular_velocity", "radius", "mass")}
    sim.set_state(**given)
    got = sim.get_state()
    for k, v in given.items():
        np.testing.assert_array_equal(got[k], v, err_msg=k)
    ids = sim.particle_ids
    assert not np.array_equal(ids, np.arange(sim.n))  # the rows are not the ids ...
    np.testing.assert_array_equal(ids, engine_order(given["position"], given["radius"]))  # ... but in space order
    np.testing.assert_array_equal(sim.state.position.to_numpy(), given["position"][ids])


def test_reorders_while_running_are_bitwise_the_same_for_any_thread_count_split_and_schedule():
    ref_sim = shuffled_pile(workers=1)
    ref = run(ref_sim, [400])
    assert ref_sim.reorders >= 2  # the schedule did reorder, mid-run
    assert_same(run(shuffled_pile(workers=2), [1, 39, 77, 203, 80]), ref)
    per_step = shuffled_pile()
    per_step.force_hooks.append(lambda s: None)  # the per-step kernel launches
    assert_same(run(per_step, [400]), ref)


def test_resume_from_a_checkpoint_continues_bitwise_and_the_checkpoint_is_in_id_order(tmp_path):
    ref_sim = shuffled_pile()
    ref = run(ref_sim, [400])
    first = shuffled_pile()
    run(first, [130])
    assert first.reorders >= 1
    ck = first.get_checkpoint()
    s = first.get_state()
    for k in ("position", "velocity", "radius"):
        np.testing.assert_array_equal(ck[f"state/{k}"], s[k])  # in id order
    np.testing.assert_array_equal(ck["order/ids"], first.particle_ids)
    save_checkpoint(tmp_path / "checkpoint.h5", Checkpoint(engine=ck, state=s, run={}))
    resumed = shuffled_pile()  # another order and history: all replaced by the checkpoint
    resumed.set_checkpoint(load_checkpoint(tmp_path / "checkpoint.h5").engine)
    np.testing.assert_array_equal(resumed.particle_ids, first.particle_ids)
    assert_same(run(resumed, [270]), ref)
    assert resumed.reorders == ref_sim.reorders


def test_a_reorder_moves_the_contact_histories_with_their_pairs():
    """Reordering changes only the order of the sums: 400 steps of a frictional pile with
    reorders every 80 steps equal the run without any to round-off (positions to 1e-12 of
    the box, velocities and spins to 1e-10 of their largest component)."""
    with_order = shuffled_pile()
    a = run(with_order, [400])
    assert with_order.reorders >= 2
    without = shuffled_pile(reordering=False)
    b = run(without, [400])
    assert np.array_equal(without.particle_ids, np.arange(without.n))
    assert np.abs(without.nlist.rows(without.nlist.shear_history)).max() > 0  # there were histories to move
    assert_round_off(state_errors(a, b, with_order.cfg.box.size[0]))


def _engine_arrays(sim) -> dict:
    """Every per-particle field and every array of the list, in row order (the owned slots'
    histories only: the others hold pushed forces, written before they are read)."""
    nl = sim.nlist
    out = {name: getattr(sim.state, name).to_numpy() for name in PARTICLE_FIELDS}
    out.update({f"list/{k}": v for k, v in nl.to_numpy().items() if k != "shear"})
    partner, count = out["list/partner"], out["list/count"]
    slots = np.arange(nl.capacity)[None, :]
    owned = (slots < count[:, None]) & (partner > np.arange(sim.n)[:, None])
    out["list/owned_shear"] = np.where(owned[..., None], nl.rows(nl.shear_history), 0.0)
    out["list/mirror"] = np.where(slots < count[:, None], nl.rows(nl.mirror), 0)
    out["list/first_owned"] = nl.first_owned.to_numpy()
    return out


@pytest.mark.parametrize("order_kind", ["random", "spatial"])
def test_the_reorder_kernel_equals_the_numpy_reorder_bitwise(order_kind):
    """RowPermutation (one kernel) against the reorder written in numpy from its definition
    (tests/support/reorder_numpy.py) on a frictional pile with pair and wall histories: every
    field and list array bitwise equal after the move, and 200 more steps bitwise the same."""
    sims = [shuffled_pile(reordering=False) for _ in range(2)]
    for sim in sims:
        run(sim, [300])
    before = _engine_arrays(sims[0])
    assert np.abs(before["list/owned_shear"]).max() > 0 and np.abs(before["wall_shear"]).max() > 0
    x = sims[0].state.position.to_numpy()
    order = (np.random.default_rng(2).permutation(sims[0].n) if order_kind == "random"
             else engine_order(x, sims[0].state.radius.to_numpy()))
    sims[0]._engine.permutation.apply(order)
    permute_numpy(sims[1].state, sims[1].nlist, order)
    for sim in sims:
        sim._order.moved(order)
    a, b = _engine_arrays(sims[0]), _engine_arrays(sims[1])
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    np.testing.assert_array_equal(a["position"], before["position"][order])
    assert sims[0].nlist.rebuild_requested
    assert_same(run(sims[0], [200]), run(sims[1], [200]))


def test_a_checkpoint_from_before_the_order_is_loaded_and_reordered():
    source = shuffled_pile(reordering=False)
    run(source, [300])
    old = {k: v for k, v in source.get_checkpoint().items() if not k.startswith("order/")}
    cont = run(source, [300])
    loaded = shuffled_pile()
    loaded.set_checkpoint(old)
    assert not np.array_equal(loaded.particle_ids, np.arange(loaded.n))
    np.testing.assert_array_equal(loaded.get_state()["position"], old["state/position"])
    assert_round_off(state_errors(run(loaded, [300]), cont, loaded.cfg.box.size[0]))


def _shuffled_small_box():
    cfg, state = small_box(phase=0.0)
    perm = np.random.default_rng(11).permutation(len(state["radius"]))
    return cfg, {k: (v[perm] if isinstance(v, np.ndarray) and v.shape[:1] == perm.shape else v)
                 for k, v in state.items()}


def _engine_run(cfg, state, nsteps=400):
    sim = Simulation(cfg)
    sim.reorder_policy = EAGER
    sim.start_shaking()
    sim.set_state(position=state["position"], velocity=state["velocity"],
                  angular_velocity=state["angular_velocity"], radius=state["radius"], mass=state["mass"])
    assert not np.array_equal(sim.particle_ids, np.arange(sim.n))
    sim.step(nsteps)
    return sim.get_state()


def test_a_shuffled_input_equals_the_numpy_reference_to_round_off():
    cfg, state = _shuffled_small_box()
    ref = ReferenceDEM.from_config(cfg, state)
    ref.step(400)
    assert_round_off(state_errors(_engine_run(cfg, state), ref.state(), cfg.box.size[0]))


@pytest.mark.skipif(not lmp_io.lammps_available(), reason=lmp_io.INSTALL_HINT)
def test_a_shuffled_input_equals_lammps_to_round_off():
    cfg, state = _shuffled_small_box()
    theirs = lmp_io.run_lammps(state, cfg, 400)
    assert_round_off(state_errors(_engine_run(cfg, state), theirs, cfg.box.size[0]))


def test_small_systems_keep_their_rows_by_default():
    sim = frictional_pile(n=150, seed=5)
    assert not sim.reorder_policy.applies(sim.n)
    s = sim.get_state()
    perm = np.random.default_rng(3).permutation(sim.n)
    sim.set_state(position=s["position"][perm], radius=s["radius"][perm])
    np.testing.assert_array_equal(sim.particle_ids, np.arange(sim.n))


def test_a_run_writes_every_output_in_id_order_with_reordering_on(tmp_path, monkeypatch):
    """A preset-driven run from a LAMMPS data file whose ids are random in space: with the engine
    reordering, every dataset of its trajectory (H5MD ids, positions, velocities, orientations,
    observables, the per-particle MSD) equals that of the run without reordering, integers
    exactly and floats to 1e-9 of the dataset's largest value (round-off grown over 2,000 steps)."""
    from support.run_cases import lammps_shuffled_run

    on = lammps_shuffled_run(tmp_path / "on", monkeypatch, EAGER)
    off = lammps_shuffled_run(tmp_path / "off", monkeypatch, ReorderPolicy(min_particles=10**9))
    assert on["reorders"] >= 1 and off["reorders"] == 0
    a, b = on["trajectory"], off["trajectory"]
    assert a.keys() == b.keys()
    ids = [k for k in a if k.endswith("/id") or k.endswith("/id/value")]
    assert ids
    for k in ids:  # H5MD's id: the particle ids, in order
        np.testing.assert_array_equal(a[k].reshape(-1, 60), np.tile(np.arange(60), (a[k].size // 60, 1)))
    x = next(k for k in a if k.endswith("position/value"))
    np.testing.assert_allclose(a[x][0], on["input_position"], rtol=0, atol=1e-15)  # the file's state, id for id
    for k in a:
        if a[k].dtype.kind == "f":  # NaN where the other run has NaN (e.g. a packing fraction undefined here)
            np.testing.assert_array_equal(np.isnan(a[k]), np.isnan(b[k]), err_msg=k)
            finite = np.isfinite(b[k])
            scale = np.max(np.abs(b[k][finite]), initial=0.0)
            assert np.max(np.abs(a[k][finite] - b[k][finite]), initial=0.0) <= 1e-9 * scale, k
        elif a[k].dtype.kind in "iub":
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)
