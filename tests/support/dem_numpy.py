"""A plain numpy transcription of docs/model.md sections 2-4 (contact law to integration), used
by the tests as an independent reference for the Taichi engine and checked itself against LAMMPS.

Nothing here is fast or clever: all N(N-1)/2 pairs every step, a dense (N, N, 3) shear-history
array (entry [i, j] with i < j belongs to the pair with del = x_i - x_j), one (N, 3) history per
wall, the LAMMPS order of operations (pair_gran_hooke_history.cpp, fix_nve_sphere.cpp).

    ref = ReferenceDEM.from_config(cfg, state)       # setup: forces without history update
    ref.step(400)
    ref.position, ref.velocity, ref.angular_velocity, ref.force, ref.torque

SI units. Walls (docs/model.md section 3: container motion): x in [0, Lx], y in [0, Ly], z in
[w(t), Lz + w(t)], all six moving with velocity w'(t) e_z, w(t) = A sin(2 pi f t + phase), t the
shaking clock.
"""

from __future__ import annotations

import math

import numpy as np

WALL_NAMES = ("x-lo", "x-hi", "y-lo", "y-hi", "z-lo", "z-hi")
INERTIA = 0.4  # solid sphere: I = 0.4 m r^2


def contact_law(delta, vr, radi, radj, omegai, omegaj, meff, shear, kn, kt, gamma_n, gamma_t, xmu, dt,
                history_update):
    """The gran/hooke/history law for M touching contacts (docs/model.md section 2: contact law).

    delta (M,3): x_i - x_j (for a wall: x_i - closest wall point); vr (M,3) = v_i - v_j;
    radi, radj, meff (M,); omegai, omegaj (M,3); shear (M,3) the history, updated in place.
    gamma_t must already be 0 when dampflag = 0; dt [s] the time step; history_update False
    in LAMMPS' setup (no advance, no projection; the Coulomb rescaling still applies). Returns (force on i (M,3), tor (M,3)) with
    torque_i -= radi tor, torque_j -= radj tor and force on j = -force on i, and the (M,) mask of
    contacts at the Coulomb limit (sliding).
    """
    delx, dely, delz = delta[:, 0], delta[:, 1], delta[:, 2]
    rsq = delx * delx + dely * dely + delz * delz
    r = np.sqrt(rsq)
    rinv = 1.0 / r
    rsqinv = 1.0 / rsq
    radsum = radi + radj
    vr1, vr2, vr3 = vr[:, 0], vr[:, 1], vr[:, 2]
    # normal and tangential relative velocity
    vnnr = vr1 * delx + vr2 * dely + vr3 * delz
    vn1, vn2, vn3 = delx * vnnr * rsqinv, dely * vnnr * rsqinv, delz * vnnr * rsqinv
    vt1, vt2, vt3 = vr1 - vn1, vr2 - vn2, vr3 - vn3
    # relative rotational velocity
    wr1 = (radi * omegai[:, 0] + radj * omegaj[:, 0]) * rinv
    wr2 = (radi * omegai[:, 1] + radj * omegaj[:, 1]) * rinv
    wr3 = (radi * omegai[:, 2] + radj * omegaj[:, 2]) * rinv
    # normal force: Hookean spring + dashpot, as ccel * del
    damp = meff * gamma_n * vnnr * rsqinv
    ccel = kn * (radsum - r) * rinv - damp
    # tangential slip velocity v_tr = v_t - w x del
    vtr1 = vt1 - (delz * wr2 - dely * wr3)
    vtr2 = vt2 - (delx * wr3 - delz * wr1)
    vtr3 = vt3 - (dely * wr1 - delx * wr2)
    # shear history: advance, then project onto the tangent plane (not during setup)
    if history_update:
        shear[:, 0] += vtr1 * dt
        shear[:, 1] += vtr2 * dt
        shear[:, 2] += vtr3 * dt
    shrmag = np.sqrt(shear[:, 0] ** 2 + shear[:, 1] ** 2 + shear[:, 2] ** 2)
    rsht = (shear[:, 0] * delx + shear[:, 1] * dely + shear[:, 2] * delz) * rsqinv
    if history_update:
        shear[:, 0] -= rsht * delx
        shear[:, 1] -= rsht * dely
        shear[:, 2] -= rsht * delz
    # tangential force: spring + dashpot, then the Coulomb limit
    fs1 = -(kt * shear[:, 0] + meff * gamma_t * vtr1)
    fs2 = -(kt * shear[:, 1] + meff * gamma_t * vtr2)
    fs3 = -(kt * shear[:, 2] + meff * gamma_t * vtr3)
    fs = np.sqrt(fs1 * fs1 + fs2 * fs2 + fs3 * fs3)
    fn = xmu * np.abs(ccel * r)
    slip = fs > fn
    keep = slip & (shrmag != 0.0)
    if keep.any():
        ratio = fn[keep] / fs[keep]
        k = keep
        if kt > 0:
            g1 = meff[k] * gamma_t * vtr1[k] / kt
            g2 = meff[k] * gamma_t * vtr2[k] / kt
            g3 = meff[k] * gamma_t * vtr3[k] / kt
            shear[k, 0] = ratio * (shear[k, 0] + g1) - g1
            shear[k, 1] = ratio * (shear[k, 1] + g2) - g2
            shear[k, 2] = ratio * (shear[k, 2] + g3) - g3
        fs1[k] *= ratio
        fs2[k] *= ratio
        fs3[k] *= ratio
    zero = slip & (shrmag == 0.0)
    fs1[zero] = 0.0
    fs2[zero] = 0.0
    fs3[zero] = 0.0
    force = np.stack([delx * ccel + fs1, dely * ccel + fs2, delz * ccel + fs3], axis=1)
    tor = np.stack([rinv * (dely * fs3 - delz * fs2), rinv * (delz * fs1 - delx * fs3),
                    rinv * (delx * fs2 - dely * fs1)], axis=1)
    return force, tor, slip


class ReferenceDEM:
    """N spheres in the shaken six-wall box, integrated as LAMMPS ``fix nve/sphere``.

    position, velocity, angular_velocity (N,3) [m, m/s, 1/s]; radius, mass (N,) [m, kg];
    box_size (Lx, Ly, Lz) [m]; contact: dict kn, kt [N/m], gamma_n, gamma_t [1/s], xmu, dampflag;
    wall: dict kn, kt, gamma_n, gamma_t, xmu (dampflag from contact); g [m/s^2] along -z; dt [s];
    amplitude [m], frequency [Hz], phase [rad] of w(t); shaking_time: the shaking clock t0 [s] of
    the initial state; shaking False: walls at rest at z in [0, Lz].

    Creating it computes the forces once without advancing any shear history (LAMMPS' setup).
    """

    def __init__(self, position, velocity, angular_velocity, radius, mass, *, box_size, contact, wall,
                 g, dt, amplitude=0.0, frequency=0.0, phase=0.0, shaking_time=0.0, shaking=True):
        self.position = np.array(position, dtype=float)
        self.velocity = np.array(velocity, dtype=float)
        self.angular_velocity = np.array(angular_velocity, dtype=float)
        self.radius = np.array(radius, dtype=float)
        self.mass = np.array(mass, dtype=float)
        self.n = len(self.position)
        self.box_size = np.array(box_size, dtype=float)
        self.contact = dict(contact)
        self.wall = dict(wall)
        self.wall.setdefault("dampflag", self.contact.get("dampflag", 1))
        self.contact.setdefault("dampflag", 1)
        self.g = float(g)
        self.dt = float(dt)
        self.amplitude, self.frequency, self.phase = float(amplitude), float(frequency), float(phase)
        self.shaking = bool(shaking)
        self.t0 = float(shaking_time)
        self.step_count = 0
        self._i, self._j = np.triu_indices(self.n, 1)
        self.pair_history = np.zeros((len(self._i), 3))  # per pair (i < j), del = x_i - x_j
        self.wall_history = np.zeros((6, self.n, 3))
        self.force = np.zeros((self.n, 3))
        self.torque = np.zeros((self.n, 3))
        # diagnostics of the last force computation
        self.touching_pairs = 0  # pairs in contact
        self.sliding_pairs = 0  # of them at the Coulomb limit (xmu > 0)
        self.wall_contacts = np.zeros(6, dtype=int)  # spheres touching each wall
        self.compute_forces(history_update=False)

    @classmethod
    def from_config(cls, cfg, state, *, shaking=True, shaking_time=None):
        """From a taichigran Config and a state dict (position, velocity, angular_velocity, radius,
        mass; shaking_time if ``shaking_time`` is None)."""
        if shaking_time is None:
            shaking_time = float(state.get("shaking_time", 0.0))
        c, w = cfg.contact, cfg.wall
        n = len(state["position"])
        return cls(
            state["position"], state.get("velocity", np.zeros((n, 3))), state.get("angular_velocity", np.zeros((n, 3))),
            state["radius"], state["mass"], box_size=cfg.box.size,
            contact=dict(kn=c.kn, kt=c.kt, gamma_n=c.gamma_n, gamma_t=c.gamma_t, xmu=c.xmu, dampflag=c.dampflag),
            wall=dict(kn=w.kn, kt=w.kt, gamma_n=w.gamma_n, gamma_t=w.gamma_t, xmu=w.xmu),
            g=cfg.gravity.g, dt=cfg.run.dt, amplitude=cfg.shaking.amplitude, frequency=cfg.shaking.frequency,
            phase=cfg.shaking.phase, shaking_time=shaking_time, shaking=shaking,
        )

    # ---- the container ------------------------------------------------------------------
    @property
    def shaking_time(self) -> float:
        return self.t0 + self.step_count * self.dt

    def container_offset(self, t=None) -> float:
        """w(t) [m]."""
        if not self.shaking:
            return 0.0
        t = self.shaking_time if t is None else t
        return self.amplitude * math.sin(2 * math.pi * self.frequency * t + self.phase)

    def container_velocity(self, t=None) -> float:
        """w'(t) [m/s]."""
        if not self.shaking:
            return 0.0
        t = self.shaking_time if t is None else t
        om = 2 * math.pi * self.frequency
        return self.amplitude * om * math.cos(om * t + self.phase)

    def wall_positions(self) -> np.ndarray:
        """(6,) plane coordinates [m] of x-lo, x-hi, y-lo, y-hi, z-lo, z-hi."""
        Lx, Ly, Lz = self.box_size
        w = self.container_offset()
        return np.array([0.0, Lx, 0.0, Ly, w, Lz + w])

    # ---- forces ---------------------------------------------------------------------------
    def compute_forces(self, history_update=True) -> None:
        """Pair contacts, the six walls, gravity at the current positions and time."""
        x, v, om, rad, m = self.position, self.velocity, self.angular_velocity, self.radius, self.mass
        f = np.zeros((self.n, 3))
        t = np.zeros((self.n, 3))
        c = self.contact
        gamma_t = c["gamma_t"] if c["dampflag"] else 0.0
        # pairs
        i, j = self._i, self._j
        delta = x[i] - x[j]
        rsq = np.einsum("ij,ij->i", delta, delta)
        radsum = rad[i] + rad[j]
        touch = rsq < radsum * radsum
        self.touching_pairs = int(np.count_nonzero(touch))
        self.sliding_pairs = 0
        self.pair_history[~touch] = 0.0
        if touch.any():
            ti, tj = i[touch], j[touch]
            hist = self.pair_history[touch]
            meff = m[ti] * m[tj] / (m[ti] + m[tj])
            fij, tor, slip = contact_law(delta[touch], v[ti] - v[tj], rad[ti], rad[tj], om[ti], om[tj], meff, hist,
                                   c["kn"], c["kt"], c["gamma_n"], gamma_t, c["xmu"], self.dt, history_update)
            self.pair_history[touch] = hist
            self.sliding_pairs = int(np.count_nonzero(slip & (self.contact["xmu"] > 0)))
            np.add.at(f, ti, fij)
            np.add.at(f, tj, -fij)
            np.add.at(t, ti, -rad[ti, None] * tor)
            np.add.at(t, tj, -rad[tj, None] * tor)
        # walls, each with its own history
        w = self.wall
        wgamma_t = w["gamma_t"] if w["dampflag"] else 0.0
        vwall = np.array([0.0, 0.0, self.container_velocity()])
        for k, plane in enumerate(self.wall_positions()):
            axis = k // 2
            d = np.zeros((self.n, 3))
            d[:, axis] = x[:, axis] - plane
            touch = d[:, axis] * d[:, axis] < rad * rad
            hist_all = self.wall_history[k]
            hist_all[~touch] = 0.0
            self.wall_contacts[k] = int(np.count_nonzero(touch))
            if not touch.any():
                continue
            hist = hist_all[touch]
            fw, tor, _ = contact_law(d[touch], v[touch] - vwall, rad[touch], np.zeros(touch.sum()), om[touch],
                                  np.zeros((touch.sum(), 3)), m[touch], hist, w["kn"], w["kt"], w["gamma_n"],
                                  wgamma_t, w["xmu"], self.dt, history_update)
            hist_all[touch] = hist
            f[touch] += fw
            t[touch] -= rad[touch, None] * tor
        # gravity
        f[:, 2] += m * (-self.g)
        self.force, self.torque = f, t

    # ---- integration: fix nve/sphere ------------------------------------------------------
    def step(self, n: int = 1) -> None:
        """Advance n velocity-Verlet steps."""
        dtf = 0.5 * self.dt
        dtfrotate = dtf / INERTIA
        for _ in range(int(n)):
            dtfm = dtf / self.mass
            dtirotate = dtfrotate / (self.radius * self.radius * self.mass)
            self.velocity += dtfm[:, None] * self.force
            self.position += self.dt * self.velocity
            self.angular_velocity += dtirotate[:, None] * self.torque
            self.step_count += 1
            self.compute_forces(history_update=True)
            self.velocity += dtfm[:, None] * self.force
            self.angular_velocity += dtirotate[:, None] * self.torque

    def state(self) -> dict:
        """The current state as a dict of copies (position, velocity, angular_velocity, force,
        torque, radius, mass, shaking_time, step)."""
        return dict(position=self.position.copy(), velocity=self.velocity.copy(),
                    angular_velocity=self.angular_velocity.copy(), force=self.force.copy(),
                    torque=self.torque.copy(), radius=self.radius.copy(), mass=self.mass.copy(),
                    shaking_time=self.shaking_time, step=self.step_count)

    def coordination_number(self) -> float:
        """Mean number of touching partners per particle (pair contacts)."""
        d = self.position[self._i] - self.position[self._j]
        rs = self.radius[self._i] + self.radius[self._j]
        return 2.0 * np.count_nonzero(np.einsum("ij,ij->i", d, d) < rs * rs) / self.n
