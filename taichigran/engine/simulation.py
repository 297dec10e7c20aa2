"""Simulation: the state, the operations of one time step, and the Taichi device.

One velocity-Verlet step (LAMMPS ``fix nve/sphere`` with ``gran/hooke/history`` and six
``wall/gran`` walls) is, per particle:

1. kick-drift: (final half kick of the previous step,) half kick, drift, rotation accumulators,
   rebuild check;
2. forces, at the wall positions of t + dt, after the neighbour-list rebuild when one was
   requested (binning, per-particle rows, mirror slots), in two sweeps (see
   :mod:`~taichigran.engine.forces`): the pair contacts each owner evaluates, then, per
   particle, the shares pushed to it, gravity and the walls.

``step(n)`` ends with the final half kick, so between calls the state holds full-step
velocities; the fused half kicks are still two separate additions, so any split of n steps into
calls gives bitwise the same trajectory. Two schedules run these operations:

* on the CPU, ``_run_workers``: one kernel launch for all n steps. Its parallel loop has one
  body per thread ("worker"); each owns a contiguous slice of particles and the workers meet at
  spin barriers. A particle's pair forces are complete once the owners of its pairs (the lower
  indices) have pushed, so each worker finishes its particles (second sweep, kicks, drift) in the
  same pass as their first sweep, while their data are in cache, except the *deferred* ones, which
  have a partner in a lower slice. A worker done with its slice does the first sweep of the
  chunks left at the top of a slower worker's slice instead of waiting (they meet through
  per-slice chunk counters). After a barrier all workers share out the second sweeps of the
  deferred and the stolen particles; a second barrier ends the step (then the rotations, in a
  loop of their own). The slices are split by work at each rebuild, plus corrections learned
  from the workers (every 16 steps a bound moves by 1/256 of a slice, shrinking the slice that
  lost more chunks to the others or, with none lost, of the worker that waited less at the
  first barrier). The schedule changes which thread does what, never the
  arithmetic. Launching a parallel Taichi loop costs ~0.1 ms on small machines (waking the
  thread pool), a tenth of a step of a 20,000-sphere box; this schedule pays it once per call
  instead of twice per step.
* on a GPU (and on the CPU while ``force_hooks`` are set): two kernel launches per step,
  ``_kick_drift`` and ``_forces`` (the two sweeps as two loops).

Both do the same arithmetic in the same order, whatever the number of workers, and give
identical results.

User code hooks in at ``force_hooks``: callables ``hook(sim)`` (typically launching a Taichi
kernel on ``sim.state``) run after every force evaluation (each step, and the setup evaluation
at the start of a run), before the next kick, e.g. to add a per-particle force; the container
motion is an object with ``@ti.func offset(t)`` / ``velocity(t)`` (see
:class:`~taichigran.engine.container.SinusoidalShaking`).
"""


import ast
import math
import os
import warnings

import numpy as np
import taichi as ti

from ..config import Config
from ..errors import InputError, SimulationError
from . import insertion, stability
from .container import N_WALLS, SinusoidalShaking
from .forces import ContactParameters, complete_force, owned_pair_forces, wall_contact
from .integrator import INERTIA_FACTOR, drift, half_kick, rotate, store_kick_factors
from .neighbors import NeighborList, list_capacity
from .runtime import init_taichi
from .state import ParticleState

vec3 = ti.types.vector(3, ti.f64)

PARTICLES_PER_WORKER = 128  # at least this many particles per CPU worker
# The CPU backend hands a parallel loop to its threads in chunks of up to 512 iterations: loop
# bodies this far apart run on different threads.
WORKER_STRIDE = 4096
RENDEZVOUS_POLLS = 50_000_000  # ~0.5 s: how long worker 0 waits for the others to start
MAX_WORKERS = 256
WAIT_STRIDE = 8  # i64 per worker in the wait counts: one cache line each
DEFERRED_CHUNK = 32  # deferred particles a worker takes at a time
OWN_CHUNK = 64  # particles of the first pass a worker takes at a time (of its slice, or stolen)
CLAIM_STRIDE = 16  # i32 per worker in the chunk counters: one cache line each
REBALANCE_STEPS = 16  # steps between load-balance adjustments
BOUND_STEP_FRACTION = 256  # a bound moves by this fraction of a slice per adjustment
POOL_SIZE = 6  # closed engines kept for reuse


@ti.data_oriented
class _Engine:
    """The Taichi side of a Simulation: its fields and the kernels of the step.

    Compiling the kernels for a new set of fields takes seconds, so engines are pooled: a new
    Simulation with the same structure (N, box, neighbour grid, motion type) takes over the
    fields and kernels of a closed one, reset to zero.
    """

    _pool: dict = {}

    def __init__(self, n, box, grid, motion):
        self.n = n
        self.box = np.asarray(box, dtype=np.float64)
        self.state = ParticleState(n)
        self.nlist = NeighborList(n, **grid)
        self.motion = motion if motion is not None else SinusoidalShaking(0.0, 0.0, 0.0)
        self.prm = ContactParameters.field(shape=())
        # walls[0] = lower corner, walls[1] = upper corner, walls[2] = wall velocity
        self.walls = ti.Vector.field(3, ti.f64, shape=3)
        # scalars: [0] dt, [1] lid height, [2] shaking (0/1); clock[0]: shaking steps
        self.scalars = ti.field(ti.f64, shape=3)
        self.clock = ti.field(ti.i64, shape=1)
        self.bad = ti.field(ti.i32, shape=2)
        # workers: [0] arrivals at the rendezvous, [1] its verdict (1 go, 2 not together),
        # [2] arrivals at barriers
        self.sync = ti.field(ti.i64, shape=3)
        # worker w owns particles bounds[w] .. bounds[w + 1] - 1, split for bounds_for[None] workers
        self.bounds = ti.field(ti.i32, shape=MAX_WORKERS + 1)
        self.bounds_for = ti.field(ti.i32, shape=())
        self.bound_offset = ti.field(ti.i32, shape=MAX_WORKERS)  # load-balance corrections to the split by work
        # deferred[i]: particle i waits for the second sweep; deferred_list[:deferred_list[n]]: all of them
        self.deferred = ti.field(ti.i32, shape=n)
        self.deferred_list = ti.field(ti.i32, shape=n + 1)
        self.deferred_count = ti.field(ti.i32, shape=MAX_WORKERS)
        self.claimed = ti.field(ti.i32, shape=2)  # deferred particles handed out, by step parity
        # chunks of slice w handed out in the first pass of a step of parity p, and how many of them
        # (the top ones) other workers took: at [(p * MAX_WORKERS + w) * CLAIM_STRIDE]
        self.chunk_claims = ti.field(ti.i32, shape=2 * MAX_WORKERS * CLAIM_STRIDE)
        self.stolen_chunks = ti.field(ti.i32, shape=2 * MAX_WORKERS * CLAIM_STRIDE)
        # a worker's drift of step s that needs a rebuild sets rebuild_due[s % 2], read by all at
        # the start of step s + 1 (nlist.flags[0] cannot serve: a fast worker's drifts of step
        # s + 1 could reach it before a slow worker has read it)
        self.rebuild_due = ti.field(ti.i32, shape=2)
        # load balance, since the last adjustment: [w * WAIT_STRIDE] worker w's polls at the first
        # barrier, [w * WAIT_STRIDE + 1] the chunks other workers took from its slice;
        # [w * WAIT_STRIDE + 2] those chunks since the last even split
        self.waits = ti.field(ti.i64, shape=MAX_WORKERS * WAIT_STRIDE)
        self.sums = ti.field(ti.f64, shape=8)
        self.wall_force_sum = ti.Vector.field(3, ti.f64, shape=N_WALLS)
        self.key = None

    @classmethod
    def acquire(cls, n, box, grid, motion):
        key = (n, box, tuple(sorted(grid.items())), type(motion) if motion is not None else None)
        free = cls._pool.get(key)
        if free and motion is None:
            engine = free.pop()
            engine.reset()
        else:
            engine = cls(n, box, grid, motion)
        engine.key = key
        return engine

    def reset(self) -> None:
        for f in (self.state.position, self.state.velocity, self.state.angular_velocity, self.state.force,
                  self.state.torque, self.state.omega_integral, self.state.omega_abs_integral,
                  self.state.wall_shear, self.state.wall_sheared, self.walls, self.clock, self.bad, self.sums):
            f.fill(0)
        self.nlist.flags.fill(0)
        self.nlist.clear_history()
        self.bounds_for[None] = 0

    def release(self) -> None:
        if self.key is None or self.key[3] is not None:
            return
        self._pool.setdefault(self.key, []).append(self)
        free = [(k, e) for k, lst in self._pool.items() for e in lst]
        if len(free) > POOL_SIZE:  # forget the oldest free engine
            k, e = free[0]
            self._pool[k].remove(e)
            e.state.destroy()
            e.nlist.destroy()

    @ti.func
    def _container(self, steps):
        """Wall corners lo, hi [m] and the container velocity [m/s] (vec3 each) after `steps`
        steps on the shaking clock."""
        w = 0.0
        wv = 0.0
        if self.scalars[2] > 0:
            t = ti.cast(steps, ti.f64) * self.scalars[0]
            w = self.motion.offset(t)
            wv = self.motion.velocity(t)
        return vec3(0.0, 0.0, w), vec3(self.box[0], self.box[1], self.scalars[1] + w), vec3(0.0, 0.0, wv)

    @ti.func
    def _advance_clock(self, advance):
        """Shaking clock and wall positions/velocity at the time of the coming force evaluation."""
        if advance and self.scalars[2] > 0:
            self.clock[0] += 1
        self.walls[0], self.walls[1], self.walls[2] = self._container(self.clock[0])
        self.nlist.flags[3] = self.n if self.nlist.flags[0] else 0

    @ti.func
    def _rebuild_if_requested(self):
        """Parallel-schedule rebuild: serial binning, then the rows in parallel (both loops run
        zero times unless a rebuild was requested)."""
        ti.loop_config(serialize=True)
        for _ in range(self.nlist.flags[0]):
            self.nlist.bin_particles(self.state)
        for i in range(self.nlist.flags[3]):
            self.nlist.rebuild_particle(self.state, i)
        for i in range(self.nlist.flags[3]):
            self.nlist.find_mirrors(i)
        if self.nlist.flags[0]:
            self._finish_rebuild(self.walls[0][2])

    @ti.func
    def _finish_rebuild(self, offset):
        """Close a rebuild; offset: the container's z offset [m] now."""
        self.nlist.flags[0] = 0
        self.nlist.flags[2] = self.nlist.flags[2] + 1
        self.nlist.ref_offset[0] = offset

    @ti.func
    def _final_kick_particle(self, i):
        half_kick(self.state, i)

    @ti.func
    def _kick_drift_particle(self, i, finish_previous, offset):
        """Kicks and drift of particle i; returns 1 when it moved too far for the list."""
        if finish_previous:
            half_kick(self.state, i)
        half_kick(self.state, i)
        drift(self.state, i, self.scalars[0])
        return self.nlist.moved_too_far(self.state, i, offset)

    @ti.func
    def _owned_forces_particle(self, i, update_history, pt: ti.template()):
        owned_pair_forces(self.state, self.nlist, self.prm[None], i, self.scalars[0], update_history, pt)

    @ti.func
    def _complete_force_particle(self, i, lo, hi, v_wall, update_history, pt: ti.template(), wt: ti.template()):
        complete_force(self.state, self.nlist, self.prm[None], i, lo, hi, v_wall, self.scalars[0],
                       update_history, pt, wt)

    @ti.kernel
    def _kick_drift(self, finish_previous: ti.i32):
        for i in range(self.n):
            if self._kick_drift_particle(i, finish_previous, self.walls[0][2]):
                self.nlist.flags[0] = 1
            rotate(self.state, i, self.scalars[0])

    @ti.kernel
    def _forces(self, update_history: ti.i32, advance: ti.i32, pt: ti.template(), wt: ti.template()):
        self._advance_clock(advance)
        self._rebuild_if_requested()
        for i in range(self.n):
            self._owned_forces_particle(i, update_history, pt)
        for i in range(self.n):
            self._complete_force_particle(i, self.walls[0], self.walls[1], self.walls[2], update_history, pt, wt)

    @ti.func
    def _rendezvous(self, w, n_workers):
        """True for every worker when all n_workers bodies run at once (then they can wait for
        each other at barriers); False for every worker when they do not, e.g. because the
        thread pool has fewer threads: then none of them does any work."""
        if w == 0:
            polls = 0
            while ti.atomic_or(self.sync[0], 0) < n_workers - 1 and polls < RENDEZVOUS_POLLS:
                polls += 1
            verdict = 2
            if ti.atomic_or(self.sync[0], 0) == n_workers - 1:
                verdict = 1
            ti.atomic_add(self.sync[1], verdict)
        else:
            ti.atomic_add(self.sync[0], 1)
            while ti.atomic_or(self.sync[1], 0) == 0:
                pass
        return ti.atomic_or(self.sync[1], 0) == 1

    @ti.func
    def _barrier(self, passed, n_workers):
        """Wait until every worker has arrived here; passed: barriers behind this worker."""
        ti.atomic_add(self.sync[2], 1)
        target = (passed + 1) * n_workers
        while ti.atomic_or(self.sync[2], 0) < target:
            pass
        return passed + 1

    @ti.func
    def _split_evenly(self, n_workers):
        """Equal slices (split by work at the next rebuild), no load-balance corrections."""
        for w in range(n_workers + 1):
            self.bounds[w] = w * self.n // n_workers
        self.bounds_for[None] = n_workers
        self._reset_balance(n_workers)

    @ti.func
    def _reset_balance(self, n_workers):
        for w in range(n_workers):
            self.waits[w * WAIT_STRIDE] = 0
            self.waits[w * WAIT_STRIDE + 1] = 0
            self.waits[w * WAIT_STRIDE + 2] = 0
            self.bound_offset[w] = 0

    @ti.func
    def _work(self, i):
        """Cost estimate of particle i per step: 4 + listed partners + 4 x touching ones."""
        return ti.cast(4 + self.nlist.count[i] + 4 * self.nlist.touching[i], ti.i64)

    @ti.func
    def _split_by_work(self, n_workers):
        """Slices of about equal work (the bottom of a bed has more contacts than its top)."""
        total = ti.cast(0, ti.i64)
        for i in range(self.n):
            total += self._work(i)
        w = 1
        done = ti.cast(0, ti.i64)
        self.bounds[0] = 0
        for i in range(self.n):
            while w < n_workers and done * n_workers >= w * total:
                self.bounds[w] = i
                w += 1
            done += self._work(i)
        while w <= n_workers:
            self.bounds[w] = self.n
            w += 1
        for b in range(1, n_workers):  # with the corrections the measured waits taught
            lo = self.bounds[b - 1] + PARTICLES_PER_WORKER // 2
            hi = self.bounds[b + 1] - PARTICLES_PER_WORKER // 2
            self.bounds[b] = ti.max(lo, ti.min(hi, self.bounds[b] + self.bound_offset[b]))
        self.bounds_for[None] = n_workers

    @ti.func
    def _worker(self, w, n_workers, n_steps, pt: ti.template(), wt: ti.template()):
        """n_steps steps of worker w (of n_workers) on its slice of particles, bounds[w] ..
        bounds[w + 1] - 1. Per step: chunk by chunk from the bottom of its slice, the owned pair
        contacts of each particle, each followed at once by its complete force, kicks and drift
        unless the particle is *deferred* (it has a partner in a lower slice, whose owner may not
        have pushed yet); once its slice is taken, the owned pair contacts of the chunks left at
        the top of the other slices (*stolen*: a faster worker helps instead of waiting);
        barrier; the deferred and the stolen particles' second sweeps, shared among all workers;
        barrier. The slices are split by work at each rebuild, with the corrections of
        _rebalance."""
        if self._rendezvous(w, n_workers):
            steps = self.clock[0]
            passed = ti.cast(0, ti.i64)
            passed = self._list_deferred(w, n_workers, passed)
            begin = ti.atomic_or(self.bounds[w], 0)
            end = ti.atomic_or(self.bounds[w + 1], 0)
            moved = 0
            for i in range(begin, end):  # the slices cover all particles: every kick factor is fresh
                store_kick_factors(self.state, i, 0.5 * self.scalars[0])
                moved |= self._kick_drift_particle(i, 0, self.walls[0][2])
                rotate(self.state, i, self.scalars[0])
            if moved or (w == 0 and self.nlist.flags[0]):
                ti.atomic_or(self.rebuild_due[1], 1)
            passed = self._barrier(passed, n_workers)
            for s in range(n_steps):
                if self.scalars[2] > 0:
                    steps += 1
                lo, hi, v_wall = self._container(steps)
                parity = s % 2
                if ti.atomic_or(self.rebuild_due[1 - parity], 0):
                    if w == 0:
                        self.nlist.bin_particles(self.state)
                    passed = self._barrier(passed, n_workers)
                    for i in range(begin, end):
                        self.nlist.rebuild_particle(self.state, i)
                    passed = self._barrier(passed, n_workers)
                    for i in range(begin, end):
                        self.nlist.find_mirrors(i)
                    if w == 0:
                        self._finish_rebuild(lo[2])
                        self._split_by_work(n_workers)
                    passed = self._list_deferred(w, n_workers, passed)
                    begin = ti.atomic_or(self.bounds[w], 0)
                    end = ti.atomic_or(self.bounds[w + 1], 0)
                last = s == n_steps - 1
                moved = 0
                claims = parity * MAX_WORKERS * CLAIM_STRIDE
                n_chunks = (end - begin + OWN_CHUNK - 1) // OWN_CHUNK
                done = 0  # the chunks of its own slice it took, from the bottom
                while ti.atomic_add(self.chunk_claims[claims + w * CLAIM_STRIDE], 1) < n_chunks:
                    for i in range(begin + done * OWN_CHUNK, ti.min(begin + (done + 1) * OWN_CHUNK, end)):
                        self._owned_forces_particle(i, 1, pt)
                        if not self.deferred[i]:
                            moved |= self._finish_particle(i, lo, hi, v_wall, last, pt, wt)
                    done += 1
                for dv in range(1, n_workers):  # then the first sweep of the others' top chunks
                    self._steal_chunks((w + dv) % n_workers, claims, pt)
                passed, waited = self._barrier_counting(passed, n_workers)
                self.waits[w * WAIT_STRIDE] += waited
                robbed = self.stolen_chunks[claims + w * CLAIM_STRIDE]
                self.waits[w * WAIT_STRIDE + 1] += robbed
                self.waits[w * WAIT_STRIDE + 2] += robbed
                if w == 0:  # every worker has read them: ready the counters of the next step
                    self.claimed[1 - parity] = 0
                    self.rebuild_due[1 - parity] = 0
                    for v in range(n_workers):
                        self.chunk_claims[(1 - parity) * MAX_WORKERS * CLAIM_STRIDE + v * CLAIM_STRIDE] = 0
                        self.stolen_chunks[(1 - parity) * MAX_WORKERS * CLAIM_STRIDE + v * CLAIM_STRIDE] = 0
                # then the particles whose second sweep waited: the deferred ones, and the stolen ones
                n_deferred = self.deferred_list[self.n]
                n_late = n_deferred
                for v in range(n_workers):
                    start, count = self._stolen_range(v, claims)
                    n_late += count
                chunk = ti.atomic_add(self.claimed[parity], DEFERRED_CHUNK)
                while chunk < n_late:
                    for q in range(chunk, ti.min(chunk + DEFERRED_CHUNK, n_late)):
                        i = self._late_particle(q, n_deferred, claims, n_workers)
                        if i >= 0:
                            moved |= self._finish_particle(i, lo, hi, v_wall, last, pt, wt)
                    chunk = ti.atomic_add(self.claimed[parity], DEFERRED_CHUNK)
                if moved:
                    ti.atomic_or(self.rebuild_due[parity], 1)
                passed = self._barrier(passed, n_workers)
                if not last:  # the rotations of the drift, in a loop of their own (it runs faster)
                    for i in range(begin, end):
                        rotate(self.state, i, self.scalars[0])
                if s % REBALANCE_STEPS == REBALANCE_STEPS - 1 and not last and n_workers > 1:
                    if w == 0:
                        self._rebalance(n_workers)
                    passed = self._list_deferred(w, n_workers, passed)
                    begin = ti.atomic_or(self.bounds[w], 0)
                    end = ti.atomic_or(self.bounds[w + 1], 0)
            if w == 0:
                self.clock[0] = steps
                self.walls[0], self.walls[1], self.walls[2] = self._container(steps)

    @ti.func
    def _steal_chunks(self, v, claims, pt: ti.template()):
        """The first sweep of the chunks left at the top of worker v's slice, one at a time, until
        v's own pass meets them; their second sweep waits for the barrier (they are counted in
        stolen_chunks). A chunk's first sweep reads only the partners j > i, none of which has
        drifted yet, and v's second sweeps below them read none of them."""
        vb = ti.atomic_or(self.bounds[v], 0)
        ve = ti.atomic_or(self.bounds[v + 1], 0)
        n_chunks = (ve - vb + OWN_CHUNK - 1) // OWN_CHUNK
        c = claims + v * CLAIM_STRIDE
        while ti.atomic_or(self.chunk_claims[c], 0) < n_chunks:
            if ti.atomic_add(self.chunk_claims[c], 1) < n_chunks:
                k = n_chunks - 1 - ti.atomic_add(self.stolen_chunks[c], 1)
                for i in range(vb + k * OWN_CHUNK, ti.min(vb + (k + 1) * OWN_CHUNK, ve)):
                    self._owned_forces_particle(i, 1, pt)

    @ti.func
    def _stolen_range(self, v, claims):
        """(first particle, count) of the chunks other workers took from worker v's slice."""
        vb = self.bounds[v]
        ve = self.bounds[v + 1]
        n_chunks = (ve - vb + OWN_CHUNK - 1) // OWN_CHUNK
        start = vb + (n_chunks - self.stolen_chunks[claims + v * CLAIM_STRIDE]) * OWN_CHUNK
        return start, ti.max(0, ve - start)

    @ti.func
    def _late_particle(self, q, n_deferred, claims, n_workers):
        """The q-th particle whose second sweep waited for the barrier: the deferred ones, then the
        stolen ones (-1 for a stolen one that is deferred as well: it is finished once, as deferred)."""
        i = -1
        if q < n_deferred:
            i = self.deferred_list[q]
        else:
            r = q - n_deferred
            for v in range(n_workers):
                start, count = self._stolen_range(v, claims)
                if r >= 0 and r < count:
                    if not self.deferred[start + r]:
                        i = start + r
                r -= count
        return i

    @ti.func
    def _barrier_counting(self, passed, n_workers):
        """_barrier, also returning how many times this worker polled (a measure of its wait)."""
        ti.atomic_add(self.sync[2], 1)
        target = (passed + 1) * n_workers
        polls = ti.cast(0, ti.i64)
        while ti.atomic_or(self.sync[2], 0) < target:
            polls += 1
        return passed + 1, polls

    @ti.func
    def _list_deferred(self, w, n_workers, passed):
        """Flag the deferred particles of worker w's slice and list all of them (deferred_list[:m],
        m = deferred_list[n]); waits at two barriers (after the bounds are final and after the
        counts). Returns the barriers passed."""
        passed = self._barrier(passed, n_workers)
        begin = ti.atomic_or(self.bounds[w], 0)
        end = ti.atomic_or(self.bounds[w + 1], 0)
        m = 0
        for i in range(begin, end):
            d = 0
            if self.nlist.count[i] > 0 and self.nlist.partner[i, 0] < begin:
                d = 1
            self.deferred[i] = d
            m += d
        self.deferred_count[w] = m
        passed = self._barrier(passed, n_workers)
        first = 0
        for v in range(w):
            first += self.deferred_count[v]
        for i in range(begin, end):
            if self.deferred[i]:
                self.deferred_list[first] = i
                first += 1
        if w == n_workers - 1:
            self.deferred_list[self.n] = first
        return passed

    @ti.func
    def _rebalance(self, n_workers):
        """Move each inner slice bound (and its correction to the split by work) by
        1/BOUND_STEP_FRACTION of the mean slice on its two sides, toward the worker that lost
        more chunks to the others over the last REBALANCE_STEPS steps or, with equal losses, that
        polled less at the first barrier (it arrived last: its slice took longer); then restart
        the counts."""
        for b in range(1, n_workers):
            lower = self.waits[(b - 1) * WAIT_STRIDE]
            upper = self.waits[b * WAIT_STRIDE]
            lower_robbed = self.waits[(b - 1) * WAIT_STRIDE + 1]
            upper_robbed = self.waits[b * WAIT_STRIDE + 1]
            step = ti.max(1, (self.bounds[b + 1] - self.bounds[b - 1]) // (2 * BOUND_STEP_FRACTION))
            if upper_robbed < lower_robbed:
                step = -step
            elif upper_robbed == lower_robbed:
                if upper > lower:
                    step = -step
                elif upper == lower:
                    step = 0
            lo = self.bounds[b - 1] + PARTICLES_PER_WORKER // 2
            hi = self.bounds[b + 1] - PARTICLES_PER_WORKER // 2
            moved = ti.max(lo, ti.min(hi, self.bounds[b] + step)) - self.bounds[b]
            self.bounds[b] += moved
            self.bound_offset[b] += moved  # kept across the re-splits by work at rebuilds
        for v in range(n_workers):
            self.waits[v * WAIT_STRIDE] = 0
            self.waits[v * WAIT_STRIDE + 1] = 0

    @ti.func
    def _finish_particle(self, i, lo, hi, v_wall, last, pt: ti.template(), wt: ti.template()):
        """Sweep 2 of particle i, then the final half kick (last step) or the kicks and drift;
        returns 1 when it moved too far for the list."""
        self._complete_force_particle(i, lo, hi, v_wall, 1, pt, wt)
        moved = 0
        if last:
            self._final_kick_particle(i)
        else:
            moved = self._kick_drift_particle(i, 1, lo[2])
        return moved

    @ti.kernel
    def _run_workers(self, n_steps: ti.i32, n_workers: ti.i32, pt: ti.template(), wt: ti.template()):
        """n_steps steps (and the final half kick) on n_workers CPU threads."""
        for k in range(3):
            self.sync[k] = 0
        for k in range(2):
            self.claimed[k] = 0
            self.rebuild_due[k] = 0
        for c in range(2 * MAX_WORKERS):
            self.chunk_claims[c * CLAIM_STRIDE] = 0
            self.stolen_chunks[c * CLAIM_STRIDE] = 0
        if self.bounds_for[None] != n_workers:
            self._split_evenly(n_workers)
        for slot in range(n_workers * WORKER_STRIDE):
            if slot % WORKER_STRIDE == 0:
                self._worker(slot // WORKER_STRIDE, n_workers, n_steps, pt, wt)

    @ti.kernel
    def _store_kick_factors(self):
        for i in range(self.n):
            store_kick_factors(self.state, i, 0.5 * self.scalars[0])

    @ti.kernel
    def _final_kick(self):
        for i in range(self.n):
            self._final_kick_particle(i)

    @ti.kernel
    def _find_bad(self):
        self.bad[0] = -1
        lo = self.walls[0]
        hi = self.walls[1]
        ti.loop_config(serialize=True)
        for i in range(self.n):
            x = self.state.position[i]
            bad = 0
            for a in ti.static(range(3)):
                if not (x[a] >= lo[a] and x[a] <= hi[a]):  # also true for NaN
                    bad = 1
            if bad and self.bad[0] < 0:
                self.bad[0] = i

    @ti.kernel
    def _sums(self):
        for k in range(8):
            self.sums[k] = 0.0
        ti.loop_config(serialize=True)
        for i in range(self.n):
            m = self.state.mass[i]
            r = self.state.radius[i]
            v = self.state.velocity[i]
            w = self.state.angular_velocity[i]
            self.sums[0] += 0.5 * m * v.dot(v)
            self.sums[1] += 0.5 * INERTIA_FACTOR * m * r * r * w.dot(w)
            touching = 0
            for k in range(self.nlist.count[i]):
                j = self.nlist.partner[i, k]
                d = self.state.position[i] - self.state.position[j]
                rs = r + self.state.radius[j]
                if d.dot(d) < rs * rs:
                    touching += 1
            self.sums[2] += ti.cast(touching, ti.f64)

    @ti.kernel
    def _refresh_list(self):
        self._advance_clock(0)
        self._rebuild_if_requested()

    @ti.kernel
    def _wall_force_kernel(self):
        self._advance_clock(0)
        for k in ti.static(range(N_WALLS)):
            self.wall_force_sum[k] = vec3(0.0)
        ti.loop_config(serialize=True)
        for i in range(self.n):
            for k in ti.static(range(N_WALLS)):
                fc, tor, s, touching = wall_contact(
                    self.state, self.prm[None], i, k, self.walls[0], self.walls[1], self.walls[2],
                    self.scalars[0], 0, True)
                if touching:
                    self.wall_force_sum[k] -= fc



class Simulation:
    """A closed, vertically shaken box of spheres.

    cfg: the resolved :class:`~taichigran.config.Config`. Raises InputError when run.dt is
    unstable. The particle sizes are drawn here (seeded by run.seed); positions come from
    :meth:`insert_particles` or :meth:`set_state`.
    """

    def __init__(self, cfg: Config, motion=None):
        self.cfg = cfg
        self.n = cfg.particles.count
        self.dt = cfg.run.dt
        self._rng = np.random.default_rng(cfg.run.seed)
        radii = insertion.draw_radii(cfg, self._rng)
        masses = cfg.particles.density * 4.0 / 3.0 * math.pi * radii**3
        stability.check_time_step(cfg, m_min=float(masses.min()))
        self.device = init_taichi(cfg.run.arch, cfg.run.threads)
        self.workers = 0  # CPU: threads of the one-launch schedule; 0: per-step kernels (GPU)
        if self.device["backend"] in ("x64", "arm64"):
            # spinning workers need a core each: never more than the cores this process may use
            cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
            threads = min(ti.lang.impl.current_cfg().cpu_max_num_threads, cores or 1)
            self.workers = max(1, min(threads, MAX_WORKERS, self.n // PARTICLES_PER_WORKER))

        self.box = np.asarray(cfg.box.size, dtype=np.float64)
        self.lid_height = insertion.insertion_height(cfg, radii)
        r_min, r_max = float(radii.min()), float(radii.max())
        skin = cfg.skin
        cutoff = 2 * r_max + skin
        margin = 2 * cfg.shaking.amplitude + cutoff
        grid = dict(
            lo=(0.0, 0.0, -margin),
            hi=(float(self.box[0]), float(self.box[1]), max(self.lid_height, float(self.box[2])) + margin),
            cutoff=cutoff, skin=skin, capacity=list_capacity(r_min, r_max, skin),
        )
        self._engine = _Engine.acquire(self.n, tuple(self.box), grid, motion)
        e = self._engine
        self.state, self.nlist, self.motion = e.state, e.nlist, e.motion
        self.prm, self.scalars, self.clock, self.bad = e.prm, e.scalars, e.clock, e.bad
        self.sums, self.wall_force_sum = e.sums, e.wall_force_sum
        self.motion.set(cfg.shaking.amplitude, cfg.shaking.frequency, cfg.shaking.phase)
        self.state.radius.from_numpy(radii)
        self.state.mass.from_numpy(masses)
        self.state.orientation.from_numpy(np.tile([1.0, 0.0, 0.0, 0.0], (self.n, 1)))
        self._set_parameters()
        self.scalars[0] = self.dt
        self.scalars[1] = self.lid_height
        self.scalars[2] = 0.0

        self.step_count = 0
        self.shaking_steps = 0
        self.shaking = False
        self.force_hooks: list = []
        self._forces_valid = False

    # ------------------------------------------------------------------ parameters
    def _set_parameters(self) -> None:
        c, w = self.cfg.contact, self.cfg.wall
        damp = 1.0 if c.dampflag else 0.0
        self.prm[None] = ContactParameters(
            kn=c.kn, kt=c.kt, gamma_n=c.gamma_n, gamma_t=c.gamma_t * damp, xmu=c.xmu,
            wall_kn=w.kn, wall_kt=w.kt, wall_gamma_n=w.gamma_n, wall_gamma_t=w.gamma_t * damp,
            wall_xmu=w.xmu, g=self.cfg.gravity.g,
        )
        self._pair_tangential = c.xmu > 0
        self._wall_tangential = w.xmu > 0

    def set_shaking(self, amplitude=None, frequency=None, phase=None) -> None:
        """Change the container motion live (amplitude [m], frequency [Hz], phase [rad])."""
        s = self.cfg.shaking
        a = s.amplitude if amplitude is None else amplitude
        f = s.frequency if frequency is None else frequency
        p = s.phase if phase is None else phase
        self.cfg = self.cfg.replace({"shaking.amplitude": a, "shaking.frequency": f, "shaking.phase": p})
        self.motion.set(a, f, p)

    def set_friction(self, xmu=None, wall_xmu=None) -> None:
        """Change the Coulomb coefficients live (pair, wall); re-checks the time step."""
        over = {}
        if xmu is not None:
            over["contact.xmu"] = xmu
        if wall_xmu is not None:
            over["wall.xmu"] = wall_xmu
        cfg = self.cfg.replace(over)
        stability.check_time_step(cfg, m_min=float(self.state.mass.to_numpy().min()))
        self.cfg = cfg
        self._set_parameters()

    def stability_limit(self) -> float:
        """Largest stable time step [s] for the current parameters and particles."""
        return stability.stability_limit(self.cfg, m_min=float(self.state.mass.to_numpy().min()))[0]

    # ------------------------------------------------------------------ protocol
    def insert_particles(self) -> None:
        """Protocol step 1: random non-overlapping positions in the insertion region, at rest."""
        radii = self.state.radius.to_numpy()
        lo = (0.0, 0.0, 0.0)
        hi = (self.box[0], self.box[1], self.lid_height)
        pos = insertion.random_positions(radii, lo, hi, self._rng)
        order = insertion.spatial_order(pos, 2 * radii.max())
        self.state.radius.from_numpy(radii[order])
        self.state.mass.from_numpy(self.state.mass.to_numpy()[order])
        self._load_kinematics(pos[order], np.zeros((self.n, 3)), np.zeros((self.n, 3)))

    def at_rest(self, since: float = 0.0) -> bool:
        """The settling criterion: at least the free-fall time of the insertion region has passed
        since ``since`` [s] (simulated time), and the mean kinetic energy per particle is below
        settle.ke_threshold * m g d."""
        g = abs(self.cfg.gravity.g)
        t_min = math.sqrt(2.0 * self.lid_height / g) if g > 0 else 0.0
        return self.time - since >= t_min and self.kinetic_energy_ratio() < self.cfg.settle.ke_threshold

    def kinetic_energy_ratio(self) -> float:
        """Mean kinetic energy per particle over m g d (m, d: the mean sphere)."""
        g = max(abs(self.cfg.gravity.g), 1e-30)
        return sum(self.kinetic_energy()) / self.n / (self.cfg.particle_mass * g * self.cfg.particles.diameter)

    def settle(self, progress=None) -> float:
        """Protocol step 2: sediment under gravity until :meth:`at_rest`, checked every
        settle.check_interval; progress(time, kinetic_energy_ratio) is called at each check.
        Returns the settling time [s]; raises SimulationError after settle.max_time.
        """
        s = self.cfg.settle
        chunk = max(1, int(round(s.check_interval / self.dt)))
        t0 = self.time
        while True:
            self.step(chunk)
            if progress is not None:
                progress(self.time - t0, self.kinetic_energy_ratio())
            if self.at_rest(since=t0):
                return self.time - t0
            if self.time - t0 >= s.max_time:
                raise SimulationError(
                    f"the bed is not at rest after settle.max_time = {s.max_time:g} s (kinetic energy "
                    f"per particle {self.kinetic_energy_ratio():.3g} m g d, threshold {s.ke_threshold:g})"
                )

    def start_shaking(self) -> None:
        """Protocol step 3: lower the lid to box.size[2] and start the shaking clock at t = 0."""
        x = self.state.position.to_numpy()
        r = self.state.radius.to_numpy()
        top = float(np.max(x[:, 2] + r))
        if top > self.box[2]:
            raise SimulationError(
                f"the bed reaches z = {top:.4g} m, above the lid at box.size[2] = {self.box[2]:.4g} m: "
                "too many particles for the box, or not settled"
            )
        self.lid_height = float(self.box[2])
        self.scalars[1] = self.lid_height
        self.scalars[2] = 1.0
        self.shaking = True
        self.shaking_steps = 0
        self.clock[0] = 0
        self._forces_valid = False  # LAMMPS-like setup: forces at t = 0 without history update

    # ------------------------------------------------------------------ stepping
    def step(self, n: int = 1) -> None:
        """Advance n velocity-Verlet steps."""
        n = int(n)
        if n <= 0:
            return
        self.clock[0] = self.shaking_steps
        if not self._forces_valid:
            self._engine._forces(0, 0, self._pair_tangential, self._wall_tangential)
            for hook in self.force_hooks:
                hook(self)
            self._forces_valid = True
        pt, wt = self._pair_tangential, self._wall_tangential
        if self.workers and not self.force_hooks:
            self.workers = min(int(self.workers), MAX_WORKERS)
            self._engine._run_workers(n, self.workers, pt, wt)
            if self._engine.sync[1] != 1:
                warnings.warn(f"taichigran: {self.workers} CPU workers could not run at once; "
                              "continuing with one", RuntimeWarning, stacklevel=2)
                self.workers = 1
                self._engine._run_workers(n, 1, pt, wt)
        else:
            self._engine._store_kick_factors()  # from the radii and masses of now
            for k in range(n):
                self._engine._kick_drift(1 if k else 0)
                self._engine._forces(1, 1, pt, wt)
                for hook in self.force_hooks:
                    hook(self)
            self._engine._final_kick()
        self.step_count += n
        if self.shaking:
            self.shaking_steps += n
        self._check()

    def _check(self) -> None:
        if self.nlist.overflowed:
            raise SimulationError(
                f"neighbour list overflow at step {self.step_count} (more than {self.nlist.capacity} "
                "partners within the cutoff): particles overlap far too much; reduce run.dt"
            )
        self._engine._find_bad()
        i = int(self.bad[0])
        if i >= 0:
            x = self.state.position[i]
            raise SimulationError(
                f"particle {i} left the container or became NaN at step {self.step_count} "
                f"(position {x[0]:.4g}, {x[1]:.4g}, {x[2]:.4g} m): the time step is too large or the input is unphysical"
            )

    # ------------------------------------------------------------------ state
    def _load_kinematics(self, position, velocity, angular_velocity) -> None:
        self.state.position.from_numpy(np.ascontiguousarray(position, dtype=np.float64))
        self.state.velocity.from_numpy(np.ascontiguousarray(velocity, dtype=np.float64))
        self.state.angular_velocity.from_numpy(np.ascontiguousarray(angular_velocity, dtype=np.float64))
        self.state.wall_shear.fill(0.0)
        self.state.wall_sheared.fill(0)
        self.nlist.clear_history()
        self._forces_valid = False

    def set_state(self, position=None, velocity=None, angular_velocity=None, radius=None,
                  orientation=None, mass=None) -> None:
        """Replace any of the per-particle arrays (numpy, (N,3) / (N,) / (N,4), SI units).

        Contact histories are cleared and the forces are recomputed (without advancing the
        history, as LAMMPS' setup does) before the next step. Changing the radius keeps the
        density (mass = rho 4/3 pi r^3) unless mass is given.
        """
        given = {}
        for name, arr, shape in (("position", position, (self.n, 3)), ("velocity", velocity, (self.n, 3)),
                                 ("angular_velocity", angular_velocity, (self.n, 3)),
                                 ("radius", radius, (self.n,)), ("orientation", orientation, (self.n, 4)),
                                 ("mass", mass, (self.n,))):
            if arr is not None:
                arr = np.asarray(arr, dtype=np.float64)
                if arr.shape != shape:
                    raise InputError(f"set_state: {name} must have shape {shape}, got {arr.shape}")
                if not np.all(np.isfinite(arr)):
                    raise InputError(f"set_state: {name} contains NaN or inf")
                given[name] = arr
        if "radius" in given:
            if np.any(given["radius"] <= 0):
                raise InputError("set_state: radii must be positive")
            if "mass" not in given:
                given["mass"] = self.cfg.particles.density * 4.0 / 3.0 * math.pi * given["radius"] ** 3
        if "mass" in given:
            if np.any(given["mass"] <= 0):
                raise InputError("set_state: masses must be positive")
            stability.check_time_step(self.cfg, m_min=float(given["mass"].min()))
        for name in ("radius", "mass"):
            if name in given:
                getattr(self.state, name).from_numpy(given[name])
        if "orientation" in given:
            q = given["orientation"]
            self.state.orientation.from_numpy(q / np.linalg.norm(q, axis=1, keepdims=True))
        kinematics = [given[name] if name in given else getattr(self.state, name).to_numpy()
                      for name in ("position", "velocity", "angular_velocity")]
        self._load_kinematics(*kinematics)

    @property
    def time(self) -> float:
        """Simulated time [s] since the simulation was created."""
        return self.step_count * self.dt

    @property
    def shaking_time(self) -> float:
        """Time [s] on the shaking clock (0 before :meth:`start_shaking`)."""
        return self.shaking_steps * self.dt

    def container_offset(self) -> float:
        """w(t) [m] at the current shaking time (0 before shaking)."""
        return self.motion.offset_py(self.shaking_time) if self.shaking else 0.0

    def container_velocity(self) -> float:
        """w'(t) [m/s] at the current shaking time (0 before shaking)."""
        return self.motion.velocity_py(self.shaking_time) if self.shaking else 0.0

    def container_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper corners [m] of the container now."""
        w = self.container_offset()
        return np.array([0.0, 0.0, w]), np.array([self.box[0], self.box[1], self.lid_height + w])

    def get_state(self) -> dict:
        """Numpy copies of the state in id order (see :mod:`taichigran.engine.state`), plus
        time, shaking_time [s], step, container_offset [m], container_velocity [m/s]."""
        s = self.state.to_numpy()
        s.update(
            time=self.time, shaking_time=self.shaking_time, step=self.step_count,
            container_offset=self.container_offset(), container_velocity=self.container_velocity(),
        )
        return s

    # ------------------------------------------------------------------ observables
    def kinetic_energy(self) -> tuple[float, float]:
        """(translational, rotational) kinetic energy [J]."""
        self._engine._sums()
        return float(self.sums[0]), float(self.sums[1])

    def coordination_number(self) -> float:
        """Mean number of touching partners per particle (pair contacts, walls excluded)."""
        if self.nlist.flags[0]:
            self._engine._refresh_list()
        self._engine._sums()
        return float(self.sums[2]) / self.n

    def wall_forces(self) -> np.ndarray:
        """(6,3) forces [N] exerted by the particles on the walls x-lo, x-hi, y-lo, y-hi, z-lo,
        z-hi, from the current positions, velocities and histories."""
        self._engine._wall_force_kernel()
        return self.wall_force_sum.to_numpy()

    # ------------------------------------------------------------------ checkpoints
    def get_checkpoint(self) -> dict:
        """Everything a bitwise-identical continuation needs, as numpy arrays and scalars."""
        ck = {f"state/{k}": v for k, v in self.state.to_numpy().items()}
        ck["state/wall_shear"] = self.state.wall_shear.to_numpy()
        ck.update({f"neighbors/{k}": v for k, v in self.nlist.to_numpy().items()})
        ck.update(
            step_count=self.step_count, shaking_steps=self.shaking_steps, shaking=int(self.shaking),
            lid_height=self.lid_height, forces_valid=int(self._forces_valid),
            amplitude=self.motion.amplitude, frequency=self.motion.frequency, phase=self.motion.phase,
            xmu=self.cfg.contact.xmu, wall_xmu=self.cfg.wall.xmu, n=self.n,
            rng_state=np.frombuffer(repr(self._rng.bit_generator.state).encode(), dtype=np.uint8),
        )
        return ck

    def _repack_rows(self, neighbors: dict, position, radius) -> dict:
        """Verlet rows of a checkpoint written with another skin (or list capacity), fitted to this
        list: the partners within this list's cutoff r_i + r_j + skin keep their slots' history, in
        order, the others (never touching, so with no history) are dropped; loading them requests
        a rebuild.
        Results do not depend on which non-touching pairs are listed, so the continuation stays
        bitwise the same."""
        partner = np.asarray(neighbors["partner"], dtype=np.int64)
        shear = np.asarray(neighbors["shear"], dtype=np.float64)
        count = np.asarray(neighbors["count"], dtype=np.int64)
        if partner.ndim != 2 or partner.shape[0] != self.n or shear.shape[:2] != partner.shape:
            raise InputError("checkpoint neighbour lists do not match this configuration (particle count differs)")
        slots = np.arange(partner.shape[1])[None, :]
        listed = slots < count[:, None]
        j = np.where(listed, partner, 0)
        d = position[:, None, :] - position[j]
        cut = radius[:, None] + radius[j] + self.nlist.skin
        keep = listed & ((d * d).sum(axis=2) < cut * cut)
        new_count = keep.sum(axis=1)
        if new_count.max(initial=0) > self.nlist.capacity:
            raise InputError("checkpoint neighbour lists do not fit this configuration's list capacity")
        order = np.argsort(~keep, axis=1, kind="stable")[:, : self.nlist.capacity]
        out = dict(neighbors)
        out["partner"] = np.take_along_axis(partner, order, axis=1)
        out["shear"] = np.take_along_axis(shear, order[:, :, None], axis=1)
        width = out["partner"].shape[1]
        if width < self.nlist.capacity:  # a narrower checkpoint: pad with empty slots
            pad = self.nlist.capacity - width
            out["partner"] = np.pad(out["partner"], ((0, 0), (0, pad)))
            out["shear"] = np.pad(out["shear"], ((0, 0), (0, pad), (0, 0)))
        out["count"] = new_count
        return out

    def set_checkpoint(self, ck: dict) -> None:
        """Restore a :meth:`get_checkpoint` dict (same particle count)."""
        if int(ck["n"]) != self.n:
            raise InputError(f"checkpoint holds {int(ck['n'])} particles, the config {self.n}")
        neighbors = {k.split("/", 1)[1]: v for k, v in ck.items() if k.startswith("neighbors/")}
        if neighbors["partner"].shape != (self.n, self.nlist.capacity):
            neighbors = self._repack_rows(neighbors, ck["state/position"], ck["state/radius"])
        self.state.load({k.split("/", 1)[1]: v for k, v in ck.items()
                         if k.startswith("state/") and k != "state/wall_shear"})
        self.state.wall_shear.from_numpy(np.ascontiguousarray(ck["state/wall_shear"]))
        self.state.wall_sheared.fill(-1)  # any wall may hold a history until the next force evaluation
        self.nlist.load(neighbors)
        self.step_count = int(ck["step_count"])
        self.shaking_steps = int(ck["shaking_steps"])
        self.shaking = bool(int(ck["shaking"]))
        self.lid_height = float(ck["lid_height"])
        self.scalars[1] = self.lid_height
        self.scalars[2] = 1.0 if self.shaking else 0.0
        self._forces_valid = bool(int(ck["forces_valid"]))
        self.set_shaking(float(ck["amplitude"]), float(ck["frequency"]), float(ck["phase"]))
        self.set_friction(float(ck["xmu"]), float(ck["wall_xmu"]))
        self._rng.bit_generator.state = ast.literal_eval(bytes(np.asarray(ck["rng_state"], dtype=np.uint8)).decode())

    def close(self) -> None:
        """Release the Taichi fields of this simulation (a later Simulation of the same shape
        reuses them and their compiled kernels)."""
        if getattr(self, "_engine", None) is not None:
            self._engine.release()
            self._engine = None

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass
