"""Numba time-integration kernel over all buildings (condensed storey chains, see :mod:`solvers.ocm`).

Each building is two uncoupled chains (its two principal directions), each of ``n`` floors. Storey
``i`` (between floor ``i-1`` and floor ``i``; floor 0 is the ground) is a *composite storey*: the
flexural spring (bending springs of its columns and beams, condensed) in series with the shear spring
(shear springs of its columns), both Takeda springs (:mod:`solvers.ocm.takeda`), plus the P-Delta
term ``-P_i / h_i * delta_i`` (``P_i`` the weight carried by the storey). The internal point between
the two series springs is massless and solved locally in every state determination (safeguarded
Newton on ``Q_b(x) = Q_s(delta - x)``, both monotone).

Time integration: Newmark average acceleration (gamma = 1/2, beta = 1/4) in relative displacements,
``M a + C v + R(u) = -M 1 a_g``, with full Newton iterations from the committed state (the tangent
of the chain is tridiagonal: Thomas algorithm). Iteration 0 starts at ``u_n`` with the committed
storey shears and tangents (no state determination); each later iteration walks every spring from
its committed state to the trial deformation (:func:`solvers.ocm.takeda.walk`), and the trial states
of the converged iterate become the committed ones. Convergence: max residual force at most
``tol`` times the building's weight. The record step is divided into ``nsub`` solver steps with the
ground acceleration interpolated linearly. When a solver step does not converge in ``max_iter``
iterations, the record step of that direction is redone from its start with twice as many sub-steps,
up to ``2 ** max_level`` times as many; a record step that still fails is accepted and counted in
``failures``. The drift maxima (storey and roof, per axis and as vectors) are taken at every solver
step, not only at record steps: with sub-steps, a peak between two record samples counts. Damping ``C = a0 M + a1 K0`` (``K0`` the initial elastic chain stiffness, without
P-Delta): stiffness-proportional (a0 = 0) or Rayleigh.

The kernel is called on windows of record steps ``[k0, k1)`` so that the driver can report progress;
all state lives in the arrays passed in.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from solvers.ocm.takeda import NSTATE, KT, walk

# per-building counters
FAIL, SUBSTEPS, MAXLEVEL = 0, 1, 2
NCOUNT = 3


@njit(cache=True)
def _storey_force(pb, pss, sb, ss, tb, ts, delta, x0, fscale):
    """Composite storey: returns (Q, k_t, x) for storey drift ``delta`` from committed states
    ``sb, ss``; the trial states at the solution are left in ``tb, ts``.

    ``x`` is the flexural part of the drift; ``x0`` the starting guess.
    """
    if pss[0] <= 0.0:  # rigid shear spring: flexural spring alone
        tb[:] = sb
        q = walk(pb, tb, delta)
        return q, tb[KT], delta
    if pb[0] <= 0.0:
        ts[:] = ss
        q = walk(pss, ts, delta)
        return q, ts[KT], 0.0
    x = x0
    lo = -1.0e300
    hi = 1.0e300
    qb = 0.0
    kb = 1.0
    ks = 1.0
    for it in range(60):
        tb[:] = sb
        qb = walk(pb, tb, x)
        kb = tb[KT]
        ts[:] = ss
        qs = walk(pss, ts, delta - x)
        ks = ts[KT]
        r = qb - qs
        if abs(r) <= 1e-12 * fscale:
            break
        if r > 0.0:
            hi = x
        else:
            lo = x
        xn = x - r / (kb + ks)
        if it > 20 or xn <= lo or xn >= hi:
            if lo > -1.0e299 and hi < 1.0e299:
                xn = 0.5 * (lo + hi)
        if xn == x or it == 59:
            break
        x = xn
    return qb, kb * ks / (kb + ks), x


@njit(cache=True)
def _chain_forces(n, so, dirn, u, spb, sps, stb, sts, tsb, tss, xb, dl, rs, geo, fscale, q, kt):
    """State determination of one chain: storey shears ``q`` and tangents ``kt`` at ``u``."""
    prev = 0.0
    for i in range(n):
        j = so + i
        delta = u[i] - prev
        prev = u[i]
        # starting guess of the series split from the last evaluation's tangents
        x0 = xb[j, dirn] + (delta - dl[j, dirn]) * rs[j, dirn]
        qi, ki, x = _storey_force(spb[j, dirn], sps[j, dirn], stb[j, dirn], sts[j, dirn],
                                  tsb[j, dirn], tss[j, dirn], delta, x0, fscale)
        xb[j, dirn] = x
        dl[j, dirn] = delta
        if sps[j, dirn][0] > 0.0 and spb[j, dirn][0] > 0.0:
            rs[j, dirn] = tss[j, dirn][KT] / (tsb[j, dirn][KT] + tss[j, dirn][KT])
        q[i] = qi - geo[j] * delta
        kt[i] = ki - geo[j]


@njit(cache=True)
def _newmark_step(n, so, dirn, dt, ag1, mass, cm, ck, spb, sps, stb, sts, tsb, tss, xb, dl, rs,
                  qcm, kcm, geo, u, v, a, un, vn, an, ut, q, kt, rr, dg, lo, up, cp, dp,
                  fscale, tol, max_iter):
    """One Newmark step of one chain; (u, v, a) committed in/out. Returns True if converged.

    Iteration 0 starts from ``u_n`` with the committed storey forces and tangents (no state
    determination); every later iteration evaluates the springs at the new trial displacements.
    """
    c1 = 4.0 / (dt * dt)
    c2 = 2.0 / dt
    for i in range(n):
        un[i] = u[so + i, dirn]
        vn[i] = v[so + i, dirn]
        an[i] = a[so + i, dirn]
        ut[i] = un[i]
        q[i] = qcm[so + i, dirn]
        kt[i] = kcm[so + i, dirn]
    converged = False
    evaluated = False
    for it in range(max_iter + 1):
        if it > 0:
            _chain_forces(n, so, dirn, ut, spb, sps, stb, sts, tsb, tss, xb, dl, rs, geo, fscale,
                          q, kt)
            evaluated = True
        rmax = 0.0
        for i in range(n):
            j = so + i
            ai = c1 * (ut[i] - un[i]) - 2.0 * c2 * vn[i] - an[i]
            vi = c2 * (ut[i] - un[i]) - vn[i]
            vb = 0.0
            if i > 0:
                vb = c2 * (ut[i - 1] - un[i - 1]) - vn[i - 1]
            cv = cm[j, dirn] * vi + ck[j, dirn] * (vi - vb)
            if i + 1 < n:
                va = c2 * (ut[i + 1] - un[i + 1]) - vn[i + 1]
                cv -= ck[j + 1, dirn] * (va - vi)
            qa = q[i + 1] if i + 1 < n else 0.0
            r = -mass[j] * ag1 - mass[j] * ai - cv - (q[i] - qa)
            rr[i] = r
            if abs(r) > rmax:
                rmax = abs(r)
            # tridiagonal effective tangent: diag, lower (i, i-1), upper (i, i+1)
            kup = kt[i + 1] if i + 1 < n else 0.0
            cup = ck[j + 1, dirn] if i + 1 < n else 0.0
            dg[i] = kt[i] + kup + c2 * (cm[j, dirn] + ck[j, dirn] + cup) + c1 * mass[j]
            up[i] = -kup - c2 * cup
            lo[i] = -kt[i] - c2 * ck[j, dirn]
        if rmax <= tol * fscale:
            converged = True
            break
        if it == max_iter:
            break
        # Thomas algorithm
        cp[0] = up[0] / dg[0]
        dp[0] = rr[0] / dg[0]
        for i in range(1, n):
            den = dg[i] - lo[i] * cp[i - 1]
            cp[i] = up[i] / den
            dp[i] = (rr[i] - lo[i] * dp[i - 1]) / den
        for i in range(n - 1, -1, -1):
            if i < n - 1:
                dp[i] -= cp[i] * dp[i + 1]
            ut[i] += dp[i]
    if not converged:
        return False
    for i in range(n):
        j = so + i
        if evaluated:  # commit the trial spring states of the last evaluation
            stb[j, dirn, :] = tsb[j, dirn, :]
            sts[j, dirn, :] = tss[j, dirn, :]
            qcm[j, dirn] = q[i]
            kcm[j, dirn] = kt[i]
        u[j, dirn] = ut[i]
        a[j, dirn] = c1 * (ut[i] - un[i]) - 2.0 * c2 * vn[i] - an[i]
        v[j, dirn] = c2 * (ut[i] - un[i]) - vn[i]
    return True


@njit(parallel=True, cache=True)
def run_window(k0, k1, ag_e, ag_n, dt_rec, nsub, max_level, tol, max_iter, dec,
               s_off, cos_t, sin_t, mass, height, geo, cm, ck, fscale,
               spb, sps, stb, sts, tsb, tss, xb, dl, rs, qcm, kcm, u, v, a,
               hist, drift_max, drift_dir_max, roof_max, roof_dir_max, t_peak, u_peak, counts):
    """Advance every building from record step ``k0`` to ``k1`` (see module docstring).

    Shapes: storeys are indexed globally ``j`` (building b owns ``s_off[b]:s_off[b+1]``); floors
    share the storey index (floor i is the top of storey i). ``spb/sps`` (nj, 2, 6) flexural/shear
    spring parameters per direction, ``stb/sts`` (nj, 2, NSTATE) their committed states and
    ``tsb/tss`` trial states, ``xb`` (nj, 2) flexural part of the drift at the last evaluation,
    ``dl`` its drift, ``rs`` its series split ratio, ``qcm/kcm`` (nj, 2) committed storey shear and
    tangent (with P-Delta), ``u v a`` (nj, 2) relative floor motion in building axes, ``hist``
    (nj, 2, nout) floor displacements in CRS axes (east, north) every ``dec`` record steps,
    ``drift_max`` (nj) max vector storey drift angle, ``drift_dir_max`` (nj, 2) per building axis,
    ``roof_max`` (nb) max vector roof drift angle, ``roof_dir_max`` (nb, 2), ``t_peak`` (nb) time of
    ``roof_max``, ``u_peak`` (nj, 2) floor displacements (CRS axes) at ``t_peak``, ``counts`` (nb, 3).
    """
    nb = s_off.size - 1
    for b in prange(nb):
        so = s_off[b]
        n = s_off[b + 1] - so
        if n == 0:
            continue
        ct = cos_t[b]
        st = sin_t[b]
        htot = 0.0
        for i in range(n):
            htot += height[so + i]
        q = np.empty(n + 1)
        kt = np.empty(n + 1)
        rr = np.empty(n)
        dg = np.empty(n)
        lo = np.empty(n)
        up = np.empty(n)
        cp = np.empty(n)
        dp = np.empty(n)
        un = np.empty(n)
        vn = np.empty(n)
        an = np.empty(n)
        ut = np.empty(n)
        # backups for retrying a record step with finer sub-steps
        bk = np.empty((n, 8))
        bsb = np.empty((n, NSTATE))
        bss = np.empty((n, NSTATE))
        # floor displacements at every accepted solver step of the record step, per direction
        traj = np.empty((2, n, nsub << max_level))
        ustart = np.empty((2, n))
        uxy = np.empty((2, n))
        m_used = np.zeros(2, dtype=np.int64)
        for k in range(k0, k1):
            for i in range(n):
                ustart[0, i] = u[so + i, 0]
                ustart[1, i] = u[so + i, 1]
            ge0 = ag_e[k]
            gn0 = ag_n[k]
            ge1 = ag_e[k + 1]
            gn1 = ag_n[k + 1]
            # ground acceleration in building axes x (along the long side) and y
            gx0 = ct * ge0 + st * gn0
            gy0 = -st * ge0 + ct * gn0
            gx1 = ct * ge1 + st * gn1
            gy1 = -st * ge1 + ct * gn1
            # the two directions are uncoupled: each is stepped (and retried) on its own
            ok_all = True
            mmax = 0
            lmax = 0
            for d in range(2):
                g0 = gx0 if d == 0 else gy0
                g1 = gx1 if d == 0 else gy1
                level = 0
                backed_up = False
                while True:
                    if level > 0:
                        _restore(n, so, d, u, v, a, xb, dl, rs, qcm, kcm, stb, sts, bk, bsb, bss)
                    elif nsub > 1:
                        _backup(n, so, d, u, v, a, xb, dl, rs, qcm, kcm, stb, sts, bk, bsb, bss)
                        backed_up = True
                    m = nsub * (1 << level)
                    h = dt_rec / m
                    ok = True
                    done = 0
                    for jsub in range(m):
                        f = (jsub + 1.0) / m
                        if not _newmark_step(n, so, d, h, g0 + f * (g1 - g0), mass, cm, ck, spb,
                                             sps, stb, sts, tsb, tss, xb, dl, rs, qcm, kcm, geo,
                                             u, v, a, un, vn, an, ut, q, kt, rr, dg, lo, up, cp,
                                             dp, fscale[b], tol, max_iter):
                            ok = False
                            break
                        for i in range(n):
                            traj[d, i, jsub] = u[so + i, d]
                        done += 1
                    if ok or level >= max_level:
                        break
                    if not backed_up:  # one step per record step: nothing was committed yet
                        _backup(n, so, d, u, v, a, xb, dl, rs, qcm, kcm, stb, sts, bk, bsb, bss)
                        backed_up = True
                    level += 1
                ok_all = ok_all and ok
                m_used[d] = m
                for jr in range(done, m):  # a failed step is accepted where it stopped
                    for i in range(n):
                        traj[d, i, jr] = u[so + i, d]
                if m > mmax:
                    mmax = m
                if level > lmax:
                    lmax = level
            if not ok_all:
                counts[b, FAIL] += 1
            counts[b, SUBSTEPS] += mmax
            if lmax > counts[b, MAXLEVEL]:
                counts[b, MAXLEVEL] = lmax
            # response measures at every solver step of the record step (a direction stepped with
            # fewer sub-steps than the other is interpolated linearly at the finer one's times)
            measures_over_substeps(b, n, so, k, dt_rec, m_used, ustart, traj, uxy, height, htot,
                                   ct, st, drift_max, drift_dir_max, roof_max, roof_dir_max,
                                   t_peak, u_peak)
            if (k + 1) % dec == 0:
                io = (k + 1) // dec
                if io < hist.shape[2]:
                    for i in range(n):
                        j = so + i
                        hist[j, 0, io] = ct * u[j, 0] - st * u[j, 1]
                        hist[j, 1, io] = st * u[j, 0] + ct * u[j, 1]


@njit(cache=True)
def measures_over_substeps(b, n, so, k, dt_rec, m_used, ustart, traj, uxy, height, htot, ct, st,
                           drift_max, drift_dir_max, roof_max, roof_dir_max, t_peak, u_peak):
    """Drift maxima at every solver step of record step ``k``: ``traj`` (2, n, m) floor
    displacements of each direction after each of its ``m_used[d]`` sub-steps, ``ustart`` (2, n)
    at the step's start; a direction stepped with fewer sub-steps than the other is interpolated
    linearly at the finer one's times. Leaves the end-of-step displacements in ``uxy``."""
    mm = m_used[0] if m_used[0] > m_used[1] else m_used[1]
    for jj in range(mm):
        for d in range(2):
            md = m_used[d]
            pos = (jj + 1.0) * md / mm  # in sub-steps of direction d
            il = int(pos)
            w = pos - il
            for i in range(n):
                lo_v = ustart[d, i] if il == 0 else traj[d, i, il - 1]
                if w > 0.0:
                    lo_v += w * (traj[d, i, il] - lo_v)
                uxy[d, i] = lo_v
        _update_measures(b, n, so, height, htot, ct, st, uxy, (k + (jj + 1.0) / mm) * dt_rec,
                         drift_max, drift_dir_max, roof_max, roof_dir_max, t_peak, u_peak)


@njit(cache=True)
def _update_measures(b, n, so, height, htot, ct, st, uxy, t, drift_max, drift_dir_max, roof_max,
                     roof_dir_max, t_peak, u_peak):
    """Running maxima of the drift measures at time ``t`` (s) from floor displacements ``uxy``
    (2, n) in building axes; ``u_peak`` (CRS axes) and ``t_peak`` follow the vector roof drift."""
    px = 0.0
    py = 0.0
    for i in range(n):
        j = so + i
        dx = uxy[0, i] - px
        dy = uxy[1, i] - py
        px = uxy[0, i]
        py = uxy[1, i]
        hh = height[j]
        r = np.sqrt(dx * dx + dy * dy) / hh
        if r > drift_max[j]:
            drift_max[j] = r
        if abs(dx) / hh > drift_dir_max[j, 0]:
            drift_dir_max[j, 0] = abs(dx) / hh
        if abs(dy) / hh > drift_dir_max[j, 1]:
            drift_dir_max[j, 1] = abs(dy) / hh
    rx = uxy[0, n - 1]
    ry = uxy[1, n - 1]
    rr_ = np.sqrt(rx * rx + ry * ry) / htot
    if abs(rx) / htot > roof_dir_max[b, 0]:
        roof_dir_max[b, 0] = abs(rx) / htot
    if abs(ry) / htot > roof_dir_max[b, 1]:
        roof_dir_max[b, 1] = abs(ry) / htot
    if rr_ > roof_max[b]:
        roof_max[b] = rr_
        t_peak[b] = t
        for i in range(n):
            j = so + i
            u_peak[j, 0] = ct * uxy[0, i] - st * uxy[1, i]
            u_peak[j, 1] = st * uxy[0, i] + ct * uxy[1, i]


@njit(cache=True)
def _backup(n, so, d, u, v, a, xb, dl, rs, qcm, kcm, stb, sts, bk, bsb, bss):
    for i in range(n):
        j = so + i
        bk[i, 0] = u[j, d]
        bk[i, 1] = v[j, d]
        bk[i, 2] = a[j, d]
        bk[i, 3] = xb[j, d]
        bk[i, 4] = dl[j, d]
        bk[i, 5] = rs[j, d]
        bk[i, 6] = qcm[j, d]
        bk[i, 7] = kcm[j, d]
        bsb[i, :] = stb[j, d, :]
        bss[i, :] = sts[j, d, :]


@njit(cache=True)
def _restore(n, so, d, u, v, a, xb, dl, rs, qcm, kcm, stb, sts, bk, bsb, bss):
    for i in range(n):
        j = so + i
        u[j, d] = bk[i, 0]
        v[j, d] = bk[i, 1]
        a[j, d] = bk[i, 2]
        xb[j, d] = bk[i, 3]
        dl[j, d] = bk[i, 4]
        rs[j, d] = bk[i, 5]
        qcm[j, d] = bk[i, 6]
        kcm[j, d] = bk[i, 7]
        stb[j, d, :] = bsb[i, :]
        sts[j, d, :] = bss[i, :]
