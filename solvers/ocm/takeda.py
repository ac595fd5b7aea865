"""Takeda hysteresis (Takeda, Sozen & Nielsen 1970) as a numba state machine.

One spring has 6 parameters ``p = (d_c, F_c, d_y, F_y, k_2, gamma)``: the primary curve is trilinear
and symmetric -- elastic ``k_0 = F_c / d_c`` up to cracking (d_c, F_c), ``k_1 = (F_y - F_c) /
(d_y - d_c)`` up to yield (d_y, F_y), then ``k_2``; ``gamma`` is the unloading exponent (0.4 in
Takeda et al.). A spring with ``d_c <= 0`` is *rigid* (used for an absent series spring).

Rules implemented (the numbers refer to the branch codes of the state vector):

1. **Primary curve** (``PRIMARY``). While the spring has never cracked in either direction it is
   elastic both ways (no hysteresis). Beyond the largest excursion of a side (its *peak*, initially
   the cracking point of that side) loading follows the primary curve and moves the peak.
2. **Unloading** (``UNLOAD``) from a point U = (d_u, F_u) is linear with the stiffness of the side
   being unloaded, set by that side's peak (d_m, F_m) (Takeda et al. 1970, as summarised by Otani
   1981, "Hysteresis models of reinforced concrete for earthquake response analysis", J. Fac. Eng.
   Univ. Tokyo 36(2)): before yielding (d_m <= d_y) the slope of the line from the peak to the
   cracking point of the opposite side, ``k_u = (F_m + F_c) / (d_m + d_c)``; after yielding
   ``k_u = K_y (d_y / d_m) ** gamma`` with ``K_y = (F_y + F_c) / (d_y + d_c)``, the slope of the line
   joining the yield point of one side to the cracking point of the other (both expressions agree at
   d_m = d_y). ``k_u`` is never below the secant ``F_m / d_m`` of the peak, so that no cycle can
   dissipate negative energy (a guard that only acts at ductilities beyond ~1000). If the
   deformation turns back before the force reaches zero, the spring reloads along the same line to
   U and then continues on the branch it was on at U (primary curve, or the reloading line it was
   following): *inner loop*.
3. **Reloading** (``RELOAD``) starts where the unloading line crosses zero force and aims at the
   peak of the opposite side (the cracking point there if that side has not cracked yet:
   *peak-oriented*); on reaching it, loading continues on the primary curve.
4. **Inner loops across zero force**: a spring unloading from a point I on a reloading line (before
   the peak was reached) remembers I; when it next reloads on that side, it first aims at I and from
   there at the peak (Takeda's "reloading toward the previous unloading point"). A new peak on
   *either* side forgets both remembered points: after the spring has gone beyond its largest
   excursion, reloading toward the opposite side aims at that side's peak (Takeda et al. 1970 as
   stated by Otani 1981), not at an inner point of an older, smaller cycle.
5. If the zero-force point already lies beyond the peak deformation of the side being reloaded (a
   degenerate case), reloading follows a line of slope ``k_0`` up to the primary curve.

The state vector (``NSTATE`` floats) holds the current point, the branch, both peaks, the unloading
line, the reloading line and the two remembered inner points. :func:`walk` moves a state from its
deformation to a new one along these rules in one call (any number of branch changes), which is what
a Newton iteration from the committed state needs; it returns the force and stores the tangent.
"""

from __future__ import annotations

import numpy as np
from numba import njit

NPARAM = 6
NSTATE = 24
PRIMARY, UNLOAD, RELOAD = 0, 1, 2
PEAK, INNER = 0, 1

# state indices
D, F, BR = 0, 1, 2
DPP, FPP, DPN, FPN = 3, 4, 5, 6          # positive / negative peak (d, F)
DU, FU, KU, RESUME = 7, 8, 9, 10         # unloading line anchor, slope, branch to resume at U
RSD, RSF, RTD, RTF, RKIND = 11, 12, 13, 14, 15  # reloading line start, target, kind of target
IPD, IPF, IPV, IND, INF, INV = 16, 17, 18, 19, 20, 21  # remembered inner points (+/-) and valid flags
KT = 22                                  # tangent stiffness at the current point


@njit(cache=True)
def init_state(p, s):
    """Virgin state at the origin."""
    s[:] = 0.0
    s[BR] = PRIMARY
    if p[0] > 0.0:
        s[DPP] = p[0]
        s[FPP] = p[1]
        s[DPN] = -p[0]
        s[FPN] = -p[1]
        s[KT] = p[1] / p[0]
    return s


@njit(cache=True)
def primary(p, d):
    """Force and tangent of the symmetric trilinear primary curve at ``d``."""
    dc, fc, dy, fy, k2 = p[0], p[1], p[2], p[3], p[4]
    a = abs(d)
    sg = 1.0 if d >= 0.0 else -1.0
    if a <= dc:
        return fc / dc * d, fc / dc
    if a <= dy:
        k1 = (fy - fc) / (dy - dc)
        return sg * (fc + k1 * (a - dc)), k1
    return sg * (fy + k2 * (a - dy)), k2


@njit(cache=True)
def unloading_stiffness(p, s, side):
    """Unloading stiffness of side ``side`` from its peak (rule 2)."""
    dc, fc, dy, fy, gam = p[0], p[1], p[2], p[3], p[5]
    if side > 0:
        dm, fm = s[DPP], s[FPP]
    else:
        dm, fm = -s[DPN], -s[FPN]
    if dm <= dy:
        ku = (fm + fc) / (dm + dc)
    else:
        ku = (fy + fc) / (dy + dc) * (dy / dm) ** gam
    sec = fm / dm
    if ku < sec:
        ku = sec
    return ku


@njit(cache=True)
def _k0_line_to_primary(p, dz, t):
    """Point where the line of slope k0 from (dz, 0) meets the primary curve on side t (rule 5)."""
    dc, fc, dy, fy, k2 = p[0], p[1], p[2], p[3], p[4]
    k0 = fc / dc
    k1 = (fy - fc) / (dy - dc)
    az = t * dz
    if k0 > k1:
        a = (fc - k1 * dc + k0 * az) / (k0 - k1)
        if a <= dy:
            f, _ = primary(p, t * a)
            return t * a, f
    a = (fy - k2 * dy + k0 * az) / (k0 - k2)
    f, _ = primary(p, t * a)
    return t * a, f


@njit(cache=True)
def _start_reload(p, s, dz, t):
    """At zero force at ``dz``: reloading toward side ``t`` (rules 3-5)."""
    s[D] = dz
    s[F] = 0.0
    s[BR] = RELOAD
    s[RSD] = dz
    s[RSF] = 0.0
    if t > 0:
        dp, fp, iv, idd, iff = s[DPP], s[FPP], s[IPV], s[IPD], s[IPF]
    else:
        dp, fp, iv, idd, iff = s[DPN], s[FPN], s[INV], s[IND], s[INF]
    if iv > 0.0 and abs(idd) < abs(dp) and (idd - dz) * t > 0.0:
        s[RTD] = idd
        s[RTF] = iff
        s[RKIND] = INNER
    elif (dp - dz) * t > 0.0:
        s[RTD] = dp
        s[RTF] = fp
        s[RKIND] = PEAK
    else:
        dtg, ftg = _k0_line_to_primary(p, dz, t)
        s[RTD] = dtg
        s[RTF] = ftg
        s[RKIND] = PEAK


@njit(cache=True)
def walk(p, s, d1):
    """Move state ``s`` (in place) to deformation ``d1``; returns the force (tangent in ``s[KT]``)."""
    if p[0] <= 0.0:  # rigid spring: no deformation allowed; callers skip it
        s[D] = d1
        return s[F]
    dc, fc = p[0], p[1]
    k0 = fc / dc
    for _ in range(64):
        d = s[D]
        inc = d1 - d
        if inc == 0.0:
            break
        dirn = 1.0 if inc > 0.0 else -1.0
        br = s[BR]
        if br == PRIMARY:
            virgin = s[DPP] <= dc and s[DPN] >= -dc
            if virgin and abs(d) <= dc and not (abs(d) == dc and d * dirn > 0.0):
                b = dirn * dc
                if (d1 - b) * dirn <= 0.0:
                    s[D] = d1
                    s[F] = k0 * d1
                    s[KT] = k0
                    break
                s[D] = b
                s[F] = dirn * fc
                continue
            side = 1.0 if d > 0.0 else -1.0
            if dirn == side:
                f, k = primary(p, d1)
                s[D] = d1
                s[F] = f
                s[KT] = k
                if side > 0.0:
                    s[DPP] = d1
                    s[FPP] = f
                else:
                    s[DPN] = d1
                    s[FPN] = f
                # a new peak ends every inner loop: reloading toward either side aims at that
                # side's peak again (rule 4 only holds while the peaks stay where they are)
                s[IPV] = 0.0
                s[INV] = 0.0
                break
            # reversal at the peak: unloading, resume the primary curve when coming back
            s[BR] = UNLOAD
            s[DU] = d
            s[FU] = s[F]
            s[KU] = unloading_stiffness(p, s, side)
            s[RESUME] = PRIMARY
            continue
        if br == UNLOAD:
            du, fu, ku = s[DU], s[FU], s[KU]
            su = 1.0 if fu > 0.0 else -1.0
            if dirn == su:  # back toward U along the same line
                if (d1 - du) * su < 0.0:
                    s[D] = d1
                    s[F] = fu + ku * (d1 - du)
                    s[KT] = ku
                    break
                s[D] = du
                s[F] = fu
                s[BR] = s[RESUME]
                continue
            dz = du - fu / ku
            if (d1 - dz) * su > 0.0:
                s[D] = d1
                s[F] = fu + ku * (d1 - du)
                s[KT] = ku
                break
            _start_reload(p, s, dz, -su)
            continue
        # RELOAD
        sd, sf, td, tf = s[RSD], s[RSF], s[RTD], s[RTF]
        t = 1.0 if tf > 0.0 else -1.0
        kr = (tf - sf) / (td - sd)
        if dirn == t:
            if (d1 - td) * t < 0.0:
                s[D] = d1
                s[F] = sf + kr * (d1 - sd)
                s[KT] = kr
                break
            s[D] = td
            s[F] = tf
            if s[RKIND] == PEAK:
                s[BR] = PRIMARY
            else:  # reached the remembered inner point: on toward the peak
                s[RSD] = td
                s[RSF] = tf
                if t > 0.0:
                    s[RTD] = s[DPP]
                    s[RTF] = s[FPP]
                    s[IPV] = 0.0
                else:
                    s[RTD] = s[DPN]
                    s[RTF] = s[FPN]
                    s[INV] = 0.0
                s[RKIND] = PEAK
            continue
        # reversal on a reloading line
        if s[F] * t > 0.0:
            if t > 0.0:
                s[IPD] = d
                s[IPF] = s[F]
                s[IPV] = 1.0
            else:
                s[IND] = d
                s[INF] = s[F]
                s[INV] = 1.0
            s[BR] = UNLOAD
            s[DU] = d
            s[FU] = s[F]
            s[KU] = unloading_stiffness(p, s, t)
            s[RESUME] = RELOAD
            continue
        _start_reload(p, s, d, -t)  # reversal right at zero force
    return s[F]


@njit(cache=True)
def trial(p, s, scratch, d1):
    """Force and tangent at ``d1`` from the committed state ``s`` (left unchanged)."""
    scratch[:] = s
    f = walk(p, scratch, d1)
    return f, scratch[KT]


def takeda_params(d_c, f_c, d_y, f_y, k_2, gamma=0.4) -> np.ndarray:
    """Validated parameter vector of one spring (see module docstring)."""
    p = np.array([d_c, f_c, d_y, f_y, k_2, gamma], dtype=np.float64)
    if d_c > 0:
        if not (0 < d_c < d_y and 0 < f_c < f_y):
            raise ValueError(f"Takeda spring needs 0 < d_c < d_y and 0 < F_c < F_y, got {p}")
        k0, k1 = f_c / d_c, (f_y - f_c) / (d_y - d_c)
        if not (k0 > k1 > 0 and 0 < k_2 <= k1):
            raise ValueError(f"Takeda spring needs k0 > k1 >= k2 > 0, got k0={k0}, k1={k1}, k2={k_2}")
    return p


def linear_params(k, d_ref=1.0e6) -> np.ndarray:
    """A spring that stays linear (stiffness ``k``) up to ``d_ref`` (m): for verification."""
    return takeda_params(d_ref, k * d_ref, 2 * d_ref, k * d_ref * 1.5, k * 0.25)


def rigid_params() -> np.ndarray:
    return np.zeros(NPARAM)


def history(p, d_path) -> np.ndarray:
    """Forces along a prescribed deformation history (a convenience for tests and plots)."""
    p = np.asarray(p, dtype=np.float64)
    s = init_state(p, np.zeros(NSTATE))
    out = np.empty(len(d_path))
    for i, d in enumerate(d_path):
        out[i] = walk(p, s, float(d))
    return out
