"""The CPU schedule: one kernel launch for all n steps of a ``Simulation.step(n)`` call.

Its parallel loop has one body per thread ("worker"); each owns a contiguous slice of particles
and the workers meet at spin barriers. A particle's pair forces are complete once the owners of
its pairs (the lower indices) have pushed, so each worker finishes its particles (second sweep,
kicks, drift) in the same pass as their first sweep, while their data are in cache, except the
*deferred* ones, which have a partner in a lower slice. The pushes to a particle that is not
deferred arrive from one thread in the order of the owners' indices and are summed on arrival;
those to a deferred particle, and those of stolen chunks (below), go to the list's slots, from
which the particle's second sweep adds them in the same order (:mod:`~taichigran.engine.forces`).
A worker done with its slice does the first sweep of the chunks left at the top of a slower
worker's slice instead of waiting (*stealing*; they meet through per-slice chunk counters).
After a barrier all workers share out the second sweeps of the deferred and the stolen
particles; a second barrier ends the step (then the rotations, in a loop of their own). The
slices are split by work at each rebuild, plus corrections learned from the workers (*load
balance*: every REBALANCE_STEPS steps a bound moves by 1/BOUND_STEP_FRACTION of a slice,
shrinking the slice that lost more chunks to the others or, with none lost, of the worker that
waited less at the first barrier).

The schedule changes which thread does what, never the arithmetic: it runs the
:class:`~taichigran.engine.step.StepOperations` in the order the per-step kernels do. Launching
a parallel Taichi loop costs ~0.1 ms on small machines (waking the thread pool), a tenth of a
step of a 20,000-sphere box; this schedule pays it once per call instead of twice per step.
"""

import taichi as ti

from .integrator import rotate

PARTICLES_PER_WORKER = 128  # at least this many particles per CPU worker
# The CPU backend hands a parallel loop to its threads in chunks of up to 512 iterations: loop
# bodies this far apart run on different threads.
WORKER_STRIDE = 4096
RENDEZVOUS_POLLS = 50_000_000  # ~0.5 s: how long worker 0 waits for the others to start
MAX_WORKERS = 256
DEFERRED_CHUNK = 32  # deferred particles a worker takes at a time
OWN_CHUNK = 64  # particles of the first pass a worker takes at a time (of its slice, or stolen)
CLAIM_STRIDE = 16  # i32 per counter in chunk_claims, stolen_chunks: one cache line each
REBALANCE_STEPS = 16  # steps between load-balance adjustments
BOUND_STEP_FRACTION = 256  # a bound moves by this fraction of a slice per adjustment

# the rendezvous verdict
TOGETHER = 1  # all workers run at once
NOT_TOGETHER = 2  # they do not (e.g. fewer threads): none of them works

#: the load-balance measurements of one worker (WorkerSchedule.balance[w]), padded to a cache line
#: (64 bytes: the workers update theirs at every step):
#: first_barrier_polls: its polls at the first barrier since the last adjustment; robbed: the chunks
#: other workers took from its slice since then; robbed_since_split: those since the last even split
WorkerBalance = ti.types.struct(first_barrier_polls=ti.i64, robbed=ti.i64, robbed_since_split=ti.i64,
                                padding=ti.types.vector(5, ti.i64))


@ti.data_oriented
class WorkerSchedule:
    """The CPU workers over the operations ``ops`` (a StepOperations) and their own fields:

    - ``arrivals``, ``verdict``: the rendezvous (workers arrived, TOGETHER or NOT_TOGETHER);
      ``barrier_arrivals``: arrivals at the spin barriers of this launch;
    - ``bounds``: worker w owns particles bounds[w] .. bounds[w + 1] - 1, split for ``split_for``
      workers; ``bound_offset``: the load-balance corrections to the split by work;
    - ``deferred[i]``: 1 where particle i's second sweep waits for the barrier;
      ``deferred_list[:deferred_list[n]]``: all of them; ``deferred_count[w]``: those of slice w;
    - ``claimed[p]``: deferred particles handed out in a step of parity p;
    - ``chunk_claims[p, w, 0]``: chunks of slice w handed out in the first pass of a step of
      parity p; ``stolen_chunks[p, w, 0]``: how many of them (the top ones) other workers took
      (the rest of each row pads the counter to a cache line);
    - ``rebuild_due[p]``: a drift of a step of parity p needs a rebuild, read by all at the
      start of the next step (nlist.flags cannot serve: a fast worker's drifts of the next step
      could reach it before a slow worker has read it);
    - ``balance[w]``: the load-balance measurements of worker w (a :data:`WorkerBalance`).
    """

    def __init__(self, ops):
        self.ops = ops
        self.n = n = ops.n
        self.state = ops.state
        self.nlist = ops.nlist
        self.arrivals = ti.field(ti.i64, shape=())
        self.verdict = ti.field(ti.i64, shape=())
        self.barrier_arrivals = ti.field(ti.i64, shape=())
        self.bounds = ti.field(ti.i32, shape=MAX_WORKERS + 1)
        self.split_for = ti.field(ti.i32, shape=())
        self.bound_offset = ti.field(ti.i32, shape=MAX_WORKERS)
        self.deferred = ti.field(ti.i32, shape=n)
        self.deferred_list = ti.field(ti.i32, shape=n + 1)
        self.deferred_count = ti.field(ti.i32, shape=MAX_WORKERS)
        self.claimed = ti.field(ti.i32, shape=2)
        self.chunk_claims = ti.field(ti.i32, shape=(2, MAX_WORKERS, CLAIM_STRIDE))
        self.stolen_chunks = ti.field(ti.i32, shape=(2, MAX_WORKERS, CLAIM_STRIDE))
        self.rebuild_due = ti.field(ti.i32, shape=2)
        self.balance = WorkerBalance.field(shape=MAX_WORKERS, layout=ti.Layout.AOS)
        self._launched = set()  # the friction modes (pt, wt) whose kernel has run

    def reset(self) -> None:
        """Forget the split (a pooled engine taken over by a new Simulation)."""
        self.split_for[None] = 0

    def compiled(self, pt: bool, wt: bool) -> bool:
        """Whether the kernel of this friction mode has run (its next launch does not compile it)."""
        return (bool(pt), bool(wt)) in self._launched

    def run(self, n_steps: int, n_workers: int, pt: bool, wt: bool) -> bool:
        """n_steps steps and the final half kick on n_workers threads (pt, wt: pair and wall
        friction on). False, with nothing done, when the workers could not all run at once."""
        self.run_workers(n_steps, n_workers, pt, wt)
        self._launched.add((bool(pt), bool(wt)))
        return self.verdict[None] == TOGETHER

    @ti.kernel
    def run_workers(self, n_steps: ti.i32, n_workers: ti.i32, pt: ti.template(), wt: ti.template()):
        """n_steps steps (and the final half kick) on n_workers CPU threads."""
        self.arrivals[None] = 0
        self.verdict[None] = 0
        self.barrier_arrivals[None] = 0
        for p in range(2):
            self.claimed[p] = 0
            self.rebuild_due[p] = 0
        for p, v in ti.ndrange(2, MAX_WORKERS):
            self.chunk_claims[p, v, 0] = 0
            self.stolen_chunks[p, v, 0] = 0
        if self.split_for[None] != n_workers:
            self._split_evenly(n_workers)
        for slot in range(n_workers * WORKER_STRIDE):
            if slot % WORKER_STRIDE == 0:
                self._worker(slot // WORKER_STRIDE, n_workers, n_steps, pt, wt)

    # ---- meeting ------------------------------------------------------------------------------
    @ti.func
    def _rendezvous(self, w, n_workers):
        """True for every worker when all n_workers bodies run at once (then they can wait for
        each other at barriers); False for every worker when they do not, e.g. because the
        thread pool has fewer threads: then none of them does any work."""
        if w == 0:
            polls = 0
            while ti.atomic_or(self.arrivals[None], 0) < n_workers - 1 and polls < RENDEZVOUS_POLLS:
                polls += 1
            verdict = NOT_TOGETHER
            if ti.atomic_or(self.arrivals[None], 0) == n_workers - 1:
                verdict = TOGETHER
            ti.atomic_add(self.verdict[None], verdict)
        else:
            ti.atomic_add(self.arrivals[None], 1)
            while ti.atomic_or(self.verdict[None], 0) == 0:
                pass
        return ti.atomic_or(self.verdict[None], 0) == TOGETHER

    @ti.func
    def _barrier(self, passed, n_workers):
        """Wait until every worker has arrived here; passed: barriers behind this worker."""
        ti.atomic_add(self.barrier_arrivals[None], 1)
        target = (passed + 1) * n_workers
        while ti.atomic_or(self.barrier_arrivals[None], 0) < target:
            pass
        return passed + 1

    @ti.func
    def _barrier_counting(self, passed, n_workers):
        """_barrier, also returning how many times this worker polled (a measure of its wait)."""
        ti.atomic_add(self.barrier_arrivals[None], 1)
        target = (passed + 1) * n_workers
        polls = ti.cast(0, ti.i64)
        while ti.atomic_or(self.barrier_arrivals[None], 0) < target:
            polls += 1
        return passed + 1, polls

    # ---- the slices ---------------------------------------------------------------------------
    @ti.func
    def _split_evenly(self, n_workers):
        """Equal slices (split by work at the next rebuild), no load-balance corrections."""
        for w in range(n_workers + 1):
            self.bounds[w] = w * self.n // n_workers
        self.split_for[None] = n_workers
        self._reset_balance(n_workers)

    @ti.func
    def _reset_balance(self, n_workers):
        for w in range(n_workers):
            self.balance[w].first_barrier_polls = 0
            self.balance[w].robbed = 0
            self.balance[w].robbed_since_split = 0
            self.bound_offset[w] = 0

    @ti.func
    def _work(self, i, pt: ti.template()):
        """Cost estimate of particle i per step: 4 + listed partners, + touching ones with pair friction."""
        w = 4 + self.nlist.count[i]
        if ti.static(pt):
            w += self.nlist.touching[i]
        return ti.cast(w, ti.i64)

    @ti.func
    def _split_by_work(self, n_workers, pt: ti.template()):
        """Slices of about equal work (the bottom of a bed has more contacts than its top)."""
        total = ti.cast(0, ti.i64)
        for i in range(self.n):
            total += self._work(i, pt)
        w = 1
        done = ti.cast(0, ti.i64)
        self.bounds[0] = 0
        for i in range(self.n):
            while w < n_workers and done * n_workers >= w * total:
                self.bounds[w] = i
                w += 1
            done += self._work(i, pt)
        while w <= n_workers:
            self.bounds[w] = self.n
            w += 1
        for b in range(1, n_workers):  # with the corrections the measured waits taught
            lo = self.bounds[b - 1] + PARTICLES_PER_WORKER // 2
            hi = self.bounds[b + 1] - PARTICLES_PER_WORKER // 2
            self.bounds[b] = ti.max(lo, ti.min(hi, self.bounds[b] + self.bound_offset[b]))
        self.split_for[None] = n_workers

    @ti.func
    def _rebalance(self, n_workers):
        """Move each inner slice bound (and its correction to the split by work) by
        1/BOUND_STEP_FRACTION of the mean slice on its two sides, toward the worker that lost
        more chunks to the others over the last REBALANCE_STEPS steps or, with equal losses, that
        polled less at the first barrier (it arrived last: its slice took longer); then restart
        the counts."""
        for b in range(1, n_workers):
            lower = self.balance[b - 1].first_barrier_polls
            upper = self.balance[b].first_barrier_polls
            lower_robbed = self.balance[b - 1].robbed
            upper_robbed = self.balance[b].robbed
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
            self.balance[v].first_barrier_polls = 0
            self.balance[v].robbed = 0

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
            if self.nlist.count[i] > 0 and self.nlist.partner[self.nlist.slot(i, 0)] < begin:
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

    # ---- stealing -----------------------------------------------------------------------------
    @ti.func
    def _steal_chunks(self, v, parity, pt: ti.template()):
        """The first sweep of the chunks left at the top of worker v's slice, one at a time, until
        v's own pass meets them; their second sweep waits for the barrier (they are counted in
        stolen_chunks), and their pushes go to the slots. A chunk's first sweep reads only the
        partners j > i, none of which has drifted yet, and v's second sweeps below them read none
        of them."""
        vb = ti.atomic_or(self.bounds[v], 0)
        ve = ti.atomic_or(self.bounds[v + 1], 0)
        n_chunks = (ve - vb + OWN_CHUNK - 1) // OWN_CHUNK
        while ti.atomic_or(self.chunk_claims[parity, v, 0], 0) < n_chunks:
            if ti.atomic_add(self.chunk_claims[parity, v, 0], 1) < n_chunks:
                k = n_chunks - 1 - ti.atomic_add(self.stolen_chunks[parity, v, 0], 1)
                for i in range(vb + k * OWN_CHUNK, ti.min(vb + (k + 1) * OWN_CHUNK, ve)):
                    f, tau = self.ops.owned_forces_particle(i, 1, pt, False)
                    self.ops.store_forces_particle(i, f, tau)

    @ti.func
    def _stolen_range(self, v, parity):
        """(first particle, count) of the chunks other workers took from worker v's slice."""
        vb = self.bounds[v]
        ve = self.bounds[v + 1]
        n_chunks = (ve - vb + OWN_CHUNK - 1) // OWN_CHUNK
        start = vb + (n_chunks - self.stolen_chunks[parity, v, 0]) * OWN_CHUNK
        return start, ti.max(0, ve - start)

    @ti.func
    def _late_particle(self, q, n_deferred, parity, n_workers):
        """The q-th particle whose second sweep waited for the barrier: the deferred ones, then the
        stolen ones (-1 for a stolen one that is deferred as well: it is finished once, as deferred);
        and the first owner whose pushes to it went to its slots (0 for a deferred one, the start
        of its stolen chunks for a stolen one)."""
        i = -1
        slots_from = 0
        if q < n_deferred:
            i = self.deferred_list[q]
        else:
            r = q - n_deferred
            for v in range(n_workers):
                start, count = self._stolen_range(v, parity)
                if r >= 0 and r < count:
                    if not self.deferred[start + r]:
                        i = start + r
                        slots_from = start
                r -= count
        return i, slots_from

    # ---- one worker ---------------------------------------------------------------------------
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
            steps = self.ops.shaking_steps[None]
            passed = ti.cast(0, ti.i64)
            passed = self._list_deferred(w, n_workers, passed)
            begin = ti.atomic_or(self.bounds[w], 0)
            end = ti.atomic_or(self.bounds[w + 1], 0)
            moved = 0
            for i in range(begin, end):
                moved |= self.ops.kick_drift_particle(i, self.state.force[i], self.state.torque[i], 0,
                                                      self.ops.wall_lo[None])
                rotate(self.state, i, self.ops.dt[None])
            if moved or (w == 0 and self.nlist.rebuild_request[None]):
                ti.atomic_or(self.rebuild_due[1], 1)
            passed = self._barrier(passed, n_workers)
            for s in range(n_steps):
                if self.ops.shaking[None] > 0:
                    steps += 1
                lo, hi, v_wall = self.ops.container(steps)
                t = self.ops.shaking_time(steps)
                g = self.ops.gravity_at(steps)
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
                        self.ops.finish_rebuild(lo)
                        self._split_by_work(n_workers, pt)
                    passed = self._list_deferred(w, n_workers, passed)
                    begin = ti.atomic_or(self.bounds[w], 0)
                    end = ti.atomic_or(self.bounds[w + 1], 0)
                last = s == n_steps - 1
                moved = 0
                n_chunks = (end - begin + OWN_CHUNK - 1) // OWN_CHUNK
                done = 0  # the chunks of its own slice it took, from the bottom
                while ti.atomic_add(self.chunk_claims[parity, w, 0], 1) < n_chunks:
                    for i in range(begin + done * OWN_CHUNK, ti.min(begin + (done + 1) * OWN_CHUNK, end)):
                        f, tau = self.ops.owned_forces_particle(i, 1, pt, self.deferred)
                        if self.deferred[i]:
                            self.ops.store_forces_particle(i, f, tau)
                        else:
                            moved |= self.ops.finish_particle(i, f, tau, self.n, lo, hi, v_wall, g, t, last, pt, wt)
                    done += 1
                for dv in range(1, n_workers):  # then the first sweep of the others' top chunks
                    self._steal_chunks((w + dv) % n_workers, parity, pt)
                passed, waited = self._barrier_counting(passed, n_workers)
                self.balance[w].first_barrier_polls += waited
                robbed = self.stolen_chunks[parity, w, 0]
                self.balance[w].robbed += robbed
                self.balance[w].robbed_since_split += robbed
                if w == 0:  # every worker has read them: ready the counters of the next step
                    self.claimed[1 - parity] = 0
                    self.rebuild_due[1 - parity] = 0
                    for v in range(n_workers):
                        self.chunk_claims[1 - parity, v, 0] = 0
                        self.stolen_chunks[1 - parity, v, 0] = 0
                # then the particles whose second sweep waited: the deferred ones, and the stolen ones
                n_deferred = self.deferred_list[self.n]
                n_late = n_deferred
                for v in range(n_workers):
                    start, count = self._stolen_range(v, parity)
                    n_late += count
                chunk = ti.atomic_add(self.claimed[parity], DEFERRED_CHUNK)
                while chunk < n_late:
                    for q in range(chunk, ti.min(chunk + DEFERRED_CHUNK, n_late)):
                        i, slots_from = self._late_particle(q, n_deferred, parity, n_workers)
                        if i >= 0:
                            moved |= self.ops.finish_particle(i, self.state.force[i], self.state.torque[i], slots_from,
                                                              lo, hi, v_wall, g, t, last, pt, wt)
                    chunk = ti.atomic_add(self.claimed[parity], DEFERRED_CHUNK)
                if moved:
                    ti.atomic_or(self.rebuild_due[parity], 1)
                passed = self._barrier(passed, n_workers)
                if not last:  # the rotations of the drift, in a loop of their own (it runs faster)
                    for i in range(begin, end):
                        rotate(self.state, i, self.ops.dt[None])
                if s % REBALANCE_STEPS == REBALANCE_STEPS - 1 and not last and n_workers > 1:
                    if w == 0:
                        self._rebalance(n_workers)
                    passed = self._list_deferred(w, n_workers, passed)
                    begin = ti.atomic_or(self.bounds[w], 0)
                    end = ti.atomic_or(self.bounds[w + 1], 0)
            if w == 0:
                self.ops.shaking_steps[None] = steps
                self.ops.wall_lo[None], self.ops.wall_hi[None], self.ops.wall_velocity[None] = self.ops.container(steps)
                self.ops.g[None] = self.ops.gravity_at(steps)
