"""Numba loops of the weakly compressible SPH solver (pure functions over contiguous SoA arrays).

The formulas (kernel, equation of state, every pair term) live in :mod:`solvers.sph.physics` and are
compiled inline into these loops; this module holds the loops themselves: the cell sort, the rate
loop, the predictor-corrector, the reductions and the probe sums.

Conventions: SI units, z up; 2D runs live in the x-z plane with ``y == 0`` for every particle, so the
same 3D loops serve both (the y extent of the cell grid is one cell). ``kind`` is 0 fluid, 1 boundary;
``halo`` is 1 for ghost copies received from another rank: they are sources in the sums, never
targets, and are not integrated.

The study's equations (2.3), (2.5) are evaluated in the standard form of Monaghan (1994) and Lo & Shao
(2002) (see :mod:`solvers.sph.physics` for each term and its source)::

    dv_a/dt   = - sum_b m_b (p_a/rho_a^2 + p_b/rho_b^2 + Pi_ab) grad_a W_ab
                + g
                + sum_b m_b 4 nu (x_ab . grad_a W_ab) / ((rho_a + rho_b)(|x_ab|^2 + eta^2)) v_ab
    drho_a/dt = sum_b m_b v_ab . grad_a W_ab  [+ delta-SPH density diffusion]

(the study prints the viscous numerator as ``(v^b - v^a)_j W_,j``; that is dimensionally a rate too
many, and Lo & Shao's term, which the study cites, has ``(x^b - x^a)_j W_,j``). Terms beyond the study
are named options (defaults in :mod:`solvers.sph.params`): Monaghan (1992) artificial viscosity
``Pi_ab``, density diffusion of Molteni & Colagrossi (2009) or Fourtakas et al. (2019), between fluid
particles. XSPH (Monaghan 1989) over fluid neighbours.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from . import physics as P
from .physics import BOUNDARY, FASTMATH, FLUID, INLET, OUTLET, kernel_sigma  # noqa: F401  (re-exported)


@njit(cache=True)
def cubic_w(q, sigma):
    """W(q) for a scalar q = r/h (m^-dim; used by probes and tests)."""
    return sigma * P.cubic_w(q)


@njit(cache=True)
def cubic_dwdq(q, sigma):
    """dW/dq for a scalar q (used by tests)."""
    return sigma * P.cubic_dwdq(q)


# ----------------------------------------------------------------------------------------------
# cell-linked list: particles sorted by cell with a stable counting sort
# ----------------------------------------------------------------------------------------------

@njit(inline="always")
def cell_of(x, y, z, ox, oy, oz, inv_s, ncx, ncy, ncz):
    """The cell of a point, x fastest: (iz * ncy + iy) * ncx + ix, clamped to the grid (both
    backends' sorts)."""
    ix = min(max(int(math.floor((x - ox) * inv_s)), 0), ncx - 1)
    iy = min(max(int(math.floor((y - oy) * inv_s)), 0), ncy - 1)
    iz = min(max(int(math.floor((z - oz) * inv_s)), 0), ncz - 1)
    return (iz * ncy + iy) * ncx + ix


@njit(cache=True, parallel=True)
def cell_indices(x, y, z, ox, oy, oz, inv_s, ncx, ncy, ncz, cell):
    """Cell of every particle (:func:`cell_of`)."""
    for i in prange(x.shape[0]):
        cell[i] = cell_of(x[i], y[i], z[i], ox, oy, oz, inv_s, ncx, ncy, ncz)


@njit(cache=True)
def counting_sort(cell, kind, ncells, perm, cell_start, fluid_before):
    """Stable counting sort by cell.

    Fills ``perm`` (new position k holds old particle perm[k]), ``cell_start`` (ncells + 1: the
    particles of cell c are k in [cell_start[c], cell_start[c+1]) after sorting) and ``fluid_before``
    (ncells + 1: number of fluid particles in cells < c, so a boundary particle can skip rows of cells
    without fluid). Stability keeps the order deterministic (bit-identical restarts).
    """
    n = cell.shape[0]
    cell_start[:] = 0
    fluid_before[:] = 0
    for i in range(n):
        c = cell[i]
        cell_start[c + 1] += 1
        if kind[i] == FLUID:
            fluid_before[c + 1] += 1
    for c in range(ncells):
        cell_start[c + 1] += cell_start[c]
        fluid_before[c + 1] += fluid_before[c]
    fill = cell_start[:ncells].copy()
    for i in range(n):
        c = cell[i]
        perm[fill[c]] = i
        fill[c] += 1


@njit(cache=True)
def mark_fluid_neighbourhood(fluid_before, ncx, ncy, ncz, reach, near):
    """``near[c] = 1`` for every cell within ``reach`` cells (in x, y and z) of a cell holding fluid,
    else 0: a boundary particle in a cell with ``near == 0`` has no fluid candidate at all, so its
    density rate is exactly 0 and the rate loop skips it in one test (most of a city's ground)."""
    near[:] = 0
    for c in range(ncx * ncy * ncz):
        if fluid_before[c + 1] == fluid_before[c]:
            continue
        ix = c % ncx
        t = c // ncx
        iy = t % ncy
        iz = t // ncy
        for kz in range(max(iz - reach, 0), min(iz + reach, ncz - 1) + 1):
            for ky in range(max(iy - reach, 0), min(iy + reach, ncy - 1) + 1):
                base = (kz * ncy + ky) * ncx
                for kx in range(max(ix - reach, 0), min(ix + reach, ncx - 1) + 1):
                    near[base + kx] = 1


@njit(cache=True, parallel=True)
def gather_f8(src, perm, dst):
    for k in prange(perm.shape[0]):
        dst[k] = src[perm[k]]


@njit(cache=True, parallel=True)
def gather_i4(src, perm, dst):
    for k in prange(perm.shape[0]):
        dst[k] = src[perm[k]]


# ----------------------------------------------------------------------------------------------
# equation of state and rates
# ----------------------------------------------------------------------------------------------

@njit(cache=True, parallel=True, fastmath=FASTMATH)
def tait_pr2(rho, rho0, b_coef, gamma, pr2):
    """p / rho^2 of every particle with Tait's equation (2.6), :func:`solvers.sph.physics.tait_pr2`."""
    inv = 1.0 / rho0
    for i in prange(rho.shape[0]):
        pr2[i] = P.tait_pr2(rho[i], inv, b_coef, gamma)


def tait_pressure(rho, rho0, b_coef, gamma):
    """Pressure (Pa) from density (numpy, for output)."""
    return b_coef * ((np.asarray(rho) / rho0) ** gamma - 1.0)


@njit(cache=True, parallel=True)
def gather_wall_normals(kind, pid, slot, normal, nbx, nby, nbz):
    """The unit wall normal of every boundary particle held, in the state's order, from the wall
    table (``normal[slot[pid]]``; 0 for fluid and open-boundary particles): the rate loop then
    reads it beside the positions instead of through two indirections per pair."""
    for i in prange(kind.shape[0]):
        sj = slot[pid[i]] if kind[i] == BOUNDARY and pid[i] < slot.shape[0] else -1
        if sj >= 0:
            nbx[i] = normal[sj, 0]
            nby[i] = normal[sj, 1]
            nbz[i] = normal[sj, 2]
        else:
            nbx[i] = 0.0
            nby[i] = 0.0
            nbz[i] = 0.0


U64 = np.uint64  # unsigned loop indices: no wrap-around test on each load
I64 = np.int64
BLOCK = 64   # particles per parallel work item (one neighbour buffer each)
NBUF = 1024  # neighbour buffer length; a particle with more candidates gets its own buffer


@njit(cache=True, inline="always")
def _boundary_rates(i, drho_i, drho, ax, ay, az, xsx, xsy, xsz):
    """A dynamic boundary particle's rates: its density rate, no acceleration, no XSPH."""
    drho[i] = drho_i
    ax[i] = 0.0
    ay[i] = 0.0
    az[i] = 0.0
    xsx[i] = 0.0
    xsy[i] = 0.0
    xsz[i] = 0.0


@njit(inline="always")
def _shift(xi, yi, zi, speed, buf, m, x, y, z, mass, rho, C):
    """The shift velocity of a fluid particle at (xi, yi, zi) moving at ``speed`` from its ``m``
    neighbours ``buf[:m]`` (:func:`solvers.sph.physics.shifting_pair`, ``shifting_velocity``)."""
    gx, gy, gz, dr = 0.0, 0.0, 0.0, 0.0
    for k in range(m):
        j = buf[k]
        dx = xi - x[j]
        dy = yi - y[j]
        dz = zi - z[j]
        tx, ty, tz, td = P.shifting_pair(dx, dy, dz, dx * dx + dy * dy + dz * dz, mass[j], rho[j],
                                         C)
        gx += tx
        gy += ty
        gz += tz
        dr += td
    return P.shifting_velocity(gx, gy, gz, dr, speed, C)


@njit(cache=True, parallel=True, fastmath=FASTMATH)
def compute_rates(x, y, z, vx, vy, vz, rho, pr2, mass, kind, halo, nbx, nby, nbz,
                  cell, cell_start, fluid_before, near_fluid, ncx, ncy, ncz, reach, C,
                  ax, ay, az, drho, xsx, xsy, xsz):
    """Rates of every held non-halo particle, gathered over its neighbours (threads over blocks of
    particles); ``C`` is the scheme's :class:`~solvers.sph.physics.RateConstants`.

    Fluid: acceleration (a*), density rate (drho), XSPH velocity correction eps * sum(...) (xs*),
    composed of the terms of :mod:`solvers.sph.physics`.
    Boundary (dynamic, Crespo et al. 2007): density rate only; acceleration and XSPH are zero.
    Sums run over all held particles (own and halo) in the cells within ``reach`` of the target's.
    ``nb*[j]``: the unit wall normal of boundary particle j (:func:`gather_wall_normals`; read only
    by the wall-normal terms, ``C.wall_pass`` > 0; arrays of length 1 otherwise).

    Two passes per particle: the candidates of its rows of cells are compacted branch-free into a
    buffer of the neighbours within 2h, then the pair terms run over the buffer without a distance
    test. (A distance test per candidate mispredicts about one branch in four; measured 1.6x slower.
    Evaluating every candidate branch-free and vectorised is slower still: rows are short.)
    """
    n = x.shape[0]
    h4 = C.h4
    nblocks = (n + BLOCK - 1) // BLOCK
    for b in prange(nblocks):
        buf0 = np.empty(NBUF, np.uint32)
        for i in range(b * BLOCK, min(n, (b + 1) * BLOCK)):
            if halo[i] != 0:
                continue
            c = cell[i]
            is_fluid = kind[i] == FLUID
            if not is_fluid and (near_fluid[c] == 0 or C.dbc == 0.0 or kind[i] != BOUNDARY):
                # no fluid within reach: the continuity sum below would add exactly nothing; or a
                # wall treatment sets the boundary density (mdbc); or an open boundary's buffer
                # particle, whose state is imposed
                _boundary_rates(i, 0.0, drho, ax, ay, az, xsx, xsy, xsz)
                continue
            ix = c % ncx
            t = c // ncx
            iy = t % ncy
            iz = t // ncy
            x_lo = max(ix - reach, 0)
            x_hi = min(ix + reach, ncx - 1)
            y_lo = max(iy - reach, 0)
            y_hi = min(iy + reach, ncy - 1)
            z_lo = max(iz - reach, 0)
            z_hi = min(iz + reach, ncz - 1)
            xi = x[i]
            yi = y[i]
            zi = z[i]
            # candidates: rows of cells; a boundary particle skips rows without fluid (only fluid
            # neighbours move and change its density)
            ncand = 0
            for kz in range(z_lo, z_hi + 1):
                for ky in range(y_lo, y_hi + 1):
                    base = (kz * ncy + ky) * ncx
                    ncand += cell_start[base + x_hi + 1] - cell_start[base + x_lo]
            buf = buf0 if ncand <= NBUF else np.empty(ncand, np.uint32)
            m = 0
            for kz in range(z_lo, z_hi + 1):
                for ky in range(y_lo, y_hi + 1):
                    base = (kz * ncy + ky) * ncx
                    if not is_fluid and fluid_before[base + x_hi + 1] == fluid_before[base + x_lo]:
                        continue
                    # unsigned indices (numba wraps a negative signed index: a compare and a
                    # select per load) and a count without a branch (`1 if a and b else 0`
                    # compiles to jumps, and one candidate in four would mispredict): the rate
                    # loop 1.13x, the same pairs in the same order (bit-identical)
                    for j in range(U64(cell_start[base + x_lo]), U64(cell_start[base + x_hi + 1])):
                        dx = xi - x[j]
                        dy = yi - y[j]
                        dz = zi - z[j]
                        r2 = dx * dx + dy * dy + dz * dz
                        buf[m] = j
                        m += I64(r2 < h4) & I64(r2 > 0.0)
            if not is_fluid:
                # dynamic boundary particle: v_a = 0, only continuity (2.5); boundary neighbours
                # have v = 0 and add exactly nothing
                d = 0.0
                for k in range(m):
                    j = buf[k]
                    d += P.boundary_pair_continuity(xi - x[j], yi - y[j], zi - z[j], vx[j], vy[j],
                                                    vz[j], mass[j], C)
                _boundary_rates(i, P.boundary_rate(d, C), drho, ax, ay, az, xsx, xsy, xsz)
                continue
            vxi = vx[i]
            vyi = vy[i]
            vzi = vz[i]
            rhoi = rho[i]
            pri = pr2[i]
            sax = 0.0
            say = 0.0
            saz = 0.0
            sd = 0.0
            sdd = 0.0
            sxx = 0.0
            sxy = 0.0
            sxz = 0.0
            for k in range(m):
                j = buf[k]
                dx = xi - x[j]
                dy = yi - y[j]
                dz = zi - z[j]
                tx, ty, tz, td, tdd, tsx, tsy, tsz = P.fluid_pair(
                    dx, dy, dz, dx * dx + dy * dy + dz * dz, vxi - vx[j], vyi - vy[j], vzi - vz[j],
                    mass[j], rhoi, rho[j], pri, pr2[j], kind[j] == FLUID, C)
                sax += tx
                say += ty
                saz += tz
                sd += td
                sdd += tdd
                sxx += tsx
                sxy += tsy
                sxz += tsz
            if C.wall_pass != 0.0:
                # the wall pairs' terms along the wall normals (a pass of its own: the pair loop
                # above stays as it is without them)
                for k in range(m):
                    j = buf[k]
                    if kind[j] != BOUNDARY:
                        continue
                    dx = xi - x[j]
                    dy = yi - y[j]
                    dz = zi - z[j]
                    tx, ty, tz = P.wall_normal_pair(
                        dx, dy, dz, dx * dx + dy * dy + dz * dz, vxi - vx[j], vyi - vy[j],
                        vzi - vz[j], mass[j], rhoi, rho[j], nbx[j], nby[j], nbz[j], C)
                    sax += tx
                    say += ty
                    saz += tz
            if C.cf_w != 0.0:
                # the bed shear: a pass of its own (inside the pass above it slowed the default
                # loop by 15 %: the compiler lays the whole loop out anew)
                for k in range(m):
                    j = buf[k]
                    if kind[j] != BOUNDARY:
                        continue
                    dx = xi - x[j]
                    dy = yi - y[j]
                    dz = zi - z[j]
                    tx, ty, tz = P.wall_friction_pair(
                        dx * dx + dy * dy + dz * dz, vxi - vx[j], vyi - vy[j], vzi - vz[j],
                        mass[j], rho[j], nbx[j], nby[j], nbz[j], C)
                    sax += tx
                    say += ty
                    saz += tz
            (ax[i], ay[i], az[i], drho[i], xsx[i], xsy[i],
             xsz[i]) = P.fluid_rates(sax, say, saz, sd, sdd, sxx, sxy, sxz, C)
            if C.shift_ah != 0.0:
                # particle shifting: a pass of its own, as the wall pass (the scheme without it
                # runs the loop it had)
                ux, uy, uz = _shift(xi, yi, zi, math.sqrt(vxi * vxi + vyi * vyi + vzi * vzi),
                                    buf, m, x, y, z, mass, rho, C)
                xsx[i] += ux
                xsy[i] += uy
                xsz[i] += uz


# ----------------------------------------------------------------------------------------------
# predictor-corrector (Monaghan 1989/1994): midpoint form with two rate evaluations per step
# ----------------------------------------------------------------------------------------------

@njit(inline="always")
def predict_particle(i, hd, x, y, z, vx, vy, vz, rho, kind, x0, y0, z0, vx0, vy0, vz0, rho0s,
                     ax, ay, az, drho, xsx, xsy, xsz, rho_floor_b):
    """Particle ``i`` (own) saved at t^n and advanced by ``hd`` = dt/2 with its rates; returns its
    squared displacement (0 for a boundary particle). Both backends' predictors."""
    rho0s[i] = rho[i]
    rho[i] = rho[i] + hd * drho[i]
    if kind[i] != FLUID:
        if kind[i] == BOUNDARY:
            rho[i] = max(rho[i], rho_floor_b)
        return 0.0
    x0[i] = x[i]
    y0[i] = y[i]
    z0[i] = z[i]
    vx0[i] = vx[i]
    vy0[i] = vy[i]
    vz0[i] = vz[i]
    ddx = hd * (vx[i] + xsx[i])
    ddy = hd * (vy[i] + xsy[i])
    ddz = hd * (vz[i] + xsz[i])
    x[i] += ddx
    y[i] += ddy
    z[i] += ddz
    vx[i] += hd * ax[i]
    vy[i] += hd * ay[i]
    vz[i] += hd * az[i]
    return ddx * ddx + ddy * ddy + ddz * ddz


@njit(inline="always")
def correct_particle(i, dt, x, y, z, vx, vy, vz, rho, kind, x0, y0, z0, vx0, vy0, vz0, rho0s,
                     ax, ay, az, drho, xsx, xsy, xsz, rho_floor_b):
    """Particle ``i`` (own) advanced from its t^n state by ``dt`` with the mid-step rates (x with
    the mid-step velocity + XSPH); returns its squared displacement. Both backends' correctors."""
    rho[i] = rho0s[i] + dt * drho[i]
    if kind[i] != FLUID:
        if kind[i] == BOUNDARY:
            rho[i] = max(rho[i], rho_floor_b)
        return 0.0
    ddx = dt * (vx[i] + xsx[i])
    ddy = dt * (vy[i] + xsy[i])
    ddz = dt * (vz[i] + xsz[i])
    x[i] = x0[i] + ddx
    y[i] = y0[i] + ddy
    z[i] = z0[i] + ddz
    vx[i] = vx0[i] + dt * ax[i]
    vy[i] = vy0[i] + dt * ay[i]
    vz[i] = vz0[i] + dt * az[i]
    return ddx * ddx + ddy * ddy + ddz * ddz


@njit(cache=True, parallel=True)
def predictor(dt, x, y, z, vx, vy, vz, rho, kind, halo,
              x0, y0, z0, vx0, vy0, vz0, rho0s, ax, ay, az, drho, xsx, xsy, xsz, rho_floor_b):
    """Save the state at t^n and advance to t^n + dt/2 with the rates at t^n
    (:func:`predict_particle`).

    Boundary densities are kept >= ``rho_floor_b`` (rho0, or 0 to switch it off): a wall that the
    water leaves would otherwise fall below rho0, pull with negative pressure and absorb fluid
    particles (the floor of DualSPHysics' dynamic boundaries).

    Returns the largest squared displacement (m^2), which the caller checks against the cell skin.
    """
    hd = 0.5 * dt
    dmax = 0.0
    for i in prange(x.shape[0]):
        if halo[i] != 0:
            continue
        dmax = max(dmax, predict_particle(i, hd, x, y, z, vx, vy, vz, rho, kind, x0, y0, z0, vx0,
                                          vy0, vz0, rho0s, ax, ay, az, drho, xsx, xsy, xsz,
                                          rho_floor_b))
    return dmax


@njit(cache=True, parallel=True)
def corrector(dt, x, y, z, vx, vy, vz, rho, kind, halo,
              x0, y0, z0, vx0, vy0, vz0, rho0s, ax, ay, az, drho, xsx, xsy, xsz, rho_floor_b):
    """Advance t^n -> t^n + dt with the rates at t^n + dt/2 (:func:`correct_particle`).

    Returns the largest squared displacement over the whole step (m^2).
    """
    dmax = 0.0
    for i in prange(x.shape[0]):
        if halo[i] != 0:
            continue
        dmax = max(dmax, correct_particle(i, dt, x, y, z, vx, vy, vz, rho, kind, x0, y0, z0, vx0,
                                          vy0, vz0, rho0s, ax, ay, az, drho, xsx, xsy, xsz,
                                          rho_floor_b))
    return dmax


# ----------------------------------------------------------------------------------------------
# reductions (no fastmath: NaN must survive)
# ----------------------------------------------------------------------------------------------

@njit(cache=True, parallel=True)
def step_limits(vx, vy, vz, rho, ax, ay, az, kind, halo):
    """(max speed^2, max |a|^2, max rho) over own fluid particles, for the time-step conditions."""
    v2 = 0.0
    a2 = 0.0
    rmax = 0.0
    for i in prange(vx.shape[0]):
        if halo[i] != 0 or kind[i] != FLUID:
            continue
        v2 = max(v2, vx[i] * vx[i] + vy[i] * vy[i] + vz[i] * vz[i])
        a2 = max(a2, ax[i] * ax[i] + ay[i] * ay[i] + az[i] * az[i])
        rmax = max(rmax, rho[i])
    return v2, a2, rmax


@njit(cache=True)
def first_bad(x, y, z, vx, vy, vz, rho, kind, halo, vmax2, rho_lo, rho_hi):
    """Index of the first own particle with a non-finite value, speed^2 > vmax2 or density outside
    [rho_lo, rho_hi]; -1 if none. Serial so that the reported particle is deterministic."""
    for i in range(x.shape[0]):
        if halo[i] != 0:
            continue
        s = x[i] + y[i] + z[i] + vx[i] + vy[i] + vz[i] + rho[i]
        if not math.isfinite(s):
            return i
        if rho[i] < rho_lo or rho[i] > rho_hi:
            return i
        if kind[i] == FLUID and vx[i] * vx[i] + vy[i] * vy[i] + vz[i] * vz[i] > vmax2:
            return i
    return -1


@njit(cache=True, parallel=True)
def fluid_sums(vx, vy, vz, mass, kind, halo):
    """(kinetic energy J, max speed^2, fluid mass kg, fluid count) over own fluid particles."""
    ke = 0.0
    v2m = 0.0
    m = 0.0
    cnt = 0
    for i in prange(vx.shape[0]):
        if halo[i] != 0 or kind[i] != FLUID:
            continue
        v2 = vx[i] * vx[i] + vy[i] * vy[i] + vz[i] * vz[i]
        ke += 0.5 * mass[i] * v2
        v2m = max(v2m, v2)
        m += mass[i]
        cnt += 1
    return ke, v2m, m, cnt


@njit(cache=True)
def outside_box(x, y, z, kind, halo, lo0, lo1, lo2, hi0, hi1, hi2, flag):
    """flag[i] = 1 for own fluid particles outside [lo, hi]; returns how many."""
    cnt = 0
    for i in range(x.shape[0]):
        f = 0
        if halo[i] == 0 and kind[i] == FLUID:
            if (x[i] < lo0 or x[i] > hi0 or y[i] < lo1 or y[i] > hi1
                    or z[i] < lo2 or z[i] > hi2):
                f = 1
                cnt += 1
        flag[i] = f
    return cnt


# ----------------------------------------------------------------------------------------------
# water-depth probes (partial sums, so that ranks can add them; points: solvers.sph.interpolation)
# ----------------------------------------------------------------------------------------------

@njit(cache=True)
def probe_column_sums(gx, gy, zs, x, y, z, rho, mass, kind, halo, h, sigma, order, cell_start,
                      ncx, ncy, ncz, ox, oy, inv_cs, reach):
    """Kernel volume fraction phi(z) = sum V_b W along vertical lines at (gx, gy) sampled at zs
    (own fluid particles, found in the columns of cells within ``reach`` of each line; ``order``:
    the cell order of the particles, empty when the arrays are sorted); returns an array
    (n_gauges, n_z) to be summed over ranks."""
    ng = gx.shape[0]
    nz = zs.shape[0]
    phi = np.zeros((ng, nz))
    h4 = 4.0 * h * h
    dz_s = zs[1] - zs[0] if nz > 1 else 1.0
    for g in range(ng):
        ix = int(math.floor((gx[g] - ox) * inv_cs))
        iy = int(math.floor((gy[g] - oy) * inv_cs))
        x_lo = max(ix - reach, 0)
        x_hi = min(ix + reach, ncx - 1)
        if x_lo > x_hi:
            continue
        for kz in range(ncz):
            for ky in range(max(iy - reach, 0), min(iy + reach, ncy - 1) + 1):
                base = (kz * ncy + ky) * ncx
                for jj in range(cell_start[base + x_lo], cell_start[base + x_hi + 1]):
                    i = order[jj] if order.shape[0] else jj
                    if halo[i] != 0 or kind[i] != FLUID:
                        continue
                    dx = gx[g] - x[i]
                    dy = gy[g] - y[i]
                    d2 = dx * dx + dy * dy
                    if d2 >= h4:
                        continue
                    half = math.sqrt(h4 - d2)
                    k0 = max(int(math.floor((z[i] - half - zs[0]) / dz_s)), 0)
                    k1 = min(int(math.ceil((z[i] + half - zs[0]) / dz_s)), nz - 1)
                    v = mass[i] / rho[i]
                    for k in range(k0, k1 + 1):
                        ddz = zs[k] - z[i]
                        r2 = d2 + ddz * ddz
                        if r2 < h4:
                            phi[g, k] += v * cubic_w(math.sqrt(r2) / h, sigma)
    return phi
