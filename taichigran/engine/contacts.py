"""The contact law: LAMMPS ``pair_style gran/hooke/history`` / ``fix wall/gran hooke/history``.

One ``@ti.func`` serves both the particle-particle and the particle-wall contact (docs/model.md
section 2: contact law); the wall is the partner j of infinite mass (m_eff = m_i, r_j = 0). The arithmetic
follows LAMMPS' source statement for statement, except three rearrangements that shorten the
chain of dependent operations from the contact's data to the Coulomb test, so that the
processor overlaps more consecutive contacts: 1/r = r (1/r^2) (a multiplication after the square root instead of a division);
w x del = (r_omega x del) / r (the cross product does not wait for 1/r); and the history's
normal part (s . n) n is taken from the old history, before the increment v_tr dt is added
(LAMMPS projects the sum; v_tr . n is zero up to round-off, so only a round-off-sized term
differs). The two agree to round-off. The Coulomb test itself is unpredictable for the
processor (about half the contacts of a settled bed slide) and resolves late in the chain, so a
wrong guess discards the next contacts' overlapped work: the caller passes the outcome of the
contact's previous evaluation (``slid_hint``), and a contact that slid then is rescaled
without a branch on the test, by selections that give the branch's bits. The hint changes the
speed, never a result (what both cost and save: docs/performance.md). The engine
evaluates each pair once (by its owner, see :mod:`taichigran.engine.forces`) and gives the
partner exactly -F and the same torque vector, so momentum is conserved to round-off.
"""

import taichi as ti

vec3 = ti.types.vector(3, ti.f64)


#: One contact law's coefficients (docs/model.md section 2: contact law): kn, kt [N/m] the normal
#: and tangential springs, gamma_n, gamma_t [1/s] the dashpots (gamma_t = 0 when dampflag = 0), xmu
#: the Coulomb coefficient. The engine holds two instances, the pair law and the wall law.
ContactLaw = ti.types.struct(kn=ti.f64, kt=ti.f64, gamma_n=ti.f64, gamma_t=ti.f64, xmu=ti.f64)


@ti.func
def hooke_history(delta_x, rsq, radsum, v_rel, r_omega, m_eff, law, shear, dt, update_history, slid_hint,
                  tangential: ti.template()):
    """Force on i and the torque vector of one touching contact (docs/model.md section 2: contact law):

    F_n = kn delta n - m_eff gamma_n v_n,  delta = radsum - r (the overlap);
    s += v_tr dt, s -= (s . n) n,  v_tr = v_t - w x del;
    F_t = -(kt s + m_eff gamma_t v_tr), capped at Fn_lim = xmu |kn delta - m_eff gamma_n (v_r . n)|
    (s rescaled with it); tor = (del x F_t) / r.

    delta_x: del = x_i - x_j (or x_i - closest wall point) [m] (vec3); rsq = |del|^2 [m^2];
    radsum: r_i + r_j (r_i for a wall) [m]; v_rel: v_r = v_i - v_j (v_i - v_wall) [m/s];
    r_omega: r_i omega_i + r_j omega_j (r_i omega_i for a wall) [m/s]; m_eff [kg];
    law: the :data:`ContactLaw` (pair or wall); shear: the contact's shear history s [m]
    (vec3); update_history: 0 during a setup force computation (s is not advanced then, as in
    LAMMPS); slid_hint: 1 where the contact slid at its previous evaluation (the last value
    returned as ``slid``), else 0: which code path to take, the same result either way;
    tangential: compile-time switch, False when xmu = 0 (then F_t = 0 exactly and there is no
    torque).

    Returns (F_i [N], tor [N], shear [m], slid: 1 where |F_t| reached the Coulomb limit, else 0);
    the caller adds F_i to i (and -F_i to j) and subtracts r_i tor from the torque of i (r_j tor
    from j).
    """
    r = ti.sqrt(rsq)
    rsqinv = 1.0 / rsq
    rinv = r * rsqinv  # 1/r, in parallel with the square root
    # normal component of the relative velocity: v_n = (v_r . n) n
    vnnr = v_rel[0] * delta_x[0] + v_rel[1] * delta_x[1] + v_rel[2] * delta_x[2]
    # normal force F_n = kn delta n - m_eff gamma_n v_n, written as ccel * delta_x (n = delta_x / r)
    damp = m_eff * law.gamma_n * vnnr * rsqinv
    overlap = radsum - r  # delta
    ccel = law.kn * overlap * rinv - damp
    force = delta_x * ccel
    tor = vec3(0.0)
    new_shear = shear
    slid = 0
    if ti.static(tangential):
        v_n = delta_x * vnnr * rsqinv
        v_t = v_rel - v_n
        # slip velocity v_tr = v_t - w x del, w = r_omega / r: (r_omega x del) / r
        r_omega_x_del = vec3(
            delta_x[2] * r_omega[1] - delta_x[1] * r_omega[2],
            delta_x[0] * r_omega[2] - delta_x[2] * r_omega[0],
            delta_x[1] * r_omega[0] - delta_x[0] * r_omega[1],
        )
        v_tr = v_t - r_omega_x_del * rinv
        # the history's normal part, (s . n) n = rsht del, from the old history
        rsht = (shear[0] * delta_x[0] + shear[1] * delta_x[1] + shear[2] * delta_x[2]) * rsqinv
        s = shear
        if update_history:
            s += v_tr * dt
        s_unprojected = s  # LAMMPS tests shrmag = |s| != 0 before the projection
        if update_history:  # project onto the tangent plane
            s -= rsht * delta_x
        # F_t = -(kt s + m_eff gamma_t v_tr)  (written (-kt) s - damp_t: the same bits)
        damp_t = m_eff * law.gamma_t * v_tr
        f_t = (-law.kt) * s - damp_t
        fs_sq = f_t[0] * f_t[0] + f_t[1] * f_t[1] + f_t[2] * f_t[2]
        # Coulomb limit Fn_lim = xmu |kn delta - m_eff gamma_n (v_r . n)|; |F_t| > Fn_lim is
        # tested on the squares, so that the square root is taken only for sliding contacts (and
        # for those that slid last time)
        fn = law.xmu * ti.abs(ccel * r)
        capped = fs_sq > fn * fn
        if slid_hint:  # it slid last time, so likely now: the rescaling as selections
            ratio = fn / ti.sqrt(fs_sq)
            rescaled = capped and s_unprojected.dot(s_unprojected) != 0.0
            s_capped = ti.select(rescaled, ratio * (s + damp_t / law.kt) - damp_t / law.kt, s)
            f_capped = ti.select(rescaled, f_t * ratio, ti.select(capped, vec3(0.0), f_t))
            s = s_capped  # (new names: Taichi 1.7 misreads a vector rebound to its own selection)
            f_t = f_capped
        elif capped:
            fs = ti.sqrt(fs_sq)
            if s_unprojected.dot(s_unprojected) != 0.0:
                s = (fn / fs) * (s + damp_t / law.kt) - damp_t / law.kt
                f_t *= fn / fs
            else:
                f_t = vec3(0.0)
        slid = ti.select(capped, 1, 0)
        force += f_t
        # tor = (del x F_t) / r
        tor = rinv * vec3(
            delta_x[1] * f_t[2] - delta_x[2] * f_t[1],
            delta_x[2] * f_t[0] - delta_x[0] * f_t[2],
            delta_x[0] * f_t[1] - delta_x[1] * f_t[0],
        )
        new_shear = s
    return force, tor, new_shear, slid
