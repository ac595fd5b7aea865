"""Static analysis of a planar OCM frame with a rigid floor diaphragm (numpy, dense).

The frame lies in the X-Z plane: column lines at ``xs`` (m), levels at ``zs`` (m, ``zs[0] = 0`` the
fixed base). Degrees of freedom: one horizontal displacement per floor (rigid diaphragm), and per
joint above the base a vertical displacement and a rotation (counter-clockwise positive).

Every member is a One Component Model element (Giberson 1967): an elastic beam-column (bending
``EI``, axial ``EA``, shear ``GA_s``) with a rotational spring in series at each end. With end
moments ``M = (M_a, M_b)`` (counter-clockwise on the member) and end rotations relative to the chord
``r = (r_a, r_b)``, the member flexibility is

    r = F M,   F = L / (6 EI) [[2, -1], [-1, 2]] + diag(f_a, f_b) + 1 / (GA_s L) [[1, 1], [1, 1]]

(``f_a, f_b`` the spring flexibilities, 0 for a rigid spring; the last term is the shear
deformation), and ``k = F^-1`` is assembled through the chord rotation ``(v_b - v_a) / L``.
Members may have rigid end zones of lengths ``r_a, r_b`` (the beam-column joints, Japanese practice:
the member face less a quarter of the depth of the member framing in); ``L`` in ``F`` is then the
flexible length ``L - r_a - r_b`` and the springs sit at the ends of the flexible part, where the
reported end moments are taken (face moments). A beam carrying a uniform load ``q`` (N/m, downward)
adds the fixed-end forces of its flexible part (``q L / 2``, ``q L^2 / 12``) and the loads of its
rigid zones, used for the gravity moments of the design.

This is what the model generator uses for the design check and what the condensation uses to derive
each storey's initial and yield-secant stiffness (:mod:`solvers.ocm.condense`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit


@dataclass
class FrameResult:
    u: np.ndarray        # (n, ncase) floor displacement, m
    col_m: np.ndarray    # (n, m, 2, ncase) column face moments (bottom, top), N m, ccw on member
    col_v: np.ndarray    # (n, m, ncase) column shear (horizontal force at the top end), N
    col_n: np.ndarray    # (n, m, ncase) column axial force, N, compression positive
    beam_m: np.ndarray   # (n, m-1, 2, ncase) beam face moments (left, right), N m, ccw on member
    beam_v: np.ndarray   # (n, m-1, 2, ncase) beam end shear (upward force on the member), N


def _member_k(L, EI, GAs, fa, fb):
    """(ne, 2, 2) bending stiffness of OCM members (see module docstring)."""
    c = L / (6.0 * EI)
    s = np.where(np.isfinite(GAs), 1.0 / (GAs * L), 0.0)
    F = np.empty(L.shape + (2, 2))
    F[..., 0, 0] = 2 * c + fa + s
    F[..., 1, 1] = 2 * c + fb + s
    F[..., 0, 1] = F[..., 1, 0] = -c + s
    return np.linalg.inv(F)


def _local_stiffness(L, EA, k, ra, rb):
    """(ne, 6, 6) local stiffness on (u_a, v_a, th_a, u_b, v_b, th_b) and the (ne, 4, 4) map R
    from node to flexible-part end displacements (v_a', th_a', v_b', th_b')."""
    ne = L.size
    Lf = L - ra - rb
    K = np.zeros((ne, 6, 6))
    ka = EA / L
    K[:, 0, 0] = K[:, 3, 3] = ka
    K[:, 0, 3] = K[:, 3, 0] = -ka
    B = np.zeros((ne, 2, 4))
    B[:, 0, 0] = B[:, 1, 0] = 1.0 / Lf
    B[:, 0, 2] = B[:, 1, 2] = -1.0 / Lf
    B[:, 0, 1] = 1.0
    B[:, 1, 3] = 1.0
    R = np.zeros((ne, 4, 4))
    R[:, 0, 0] = R[:, 1, 1] = R[:, 2, 2] = R[:, 3, 3] = 1.0
    R[:, 0, 1] = ra
    R[:, 2, 3] = -rb
    BR = np.einsum("eij,ejk->eik", B, R)
    Kb = np.einsum("eji,ejk,ekl->eil", BR, k, BR)
    idx = np.array([1, 2, 4, 5])
    K[:, idx[:, None], idx[None, :]] = Kb
    return K, R, B


# rotation of a vertical member (bottom -> top): local x = global Z, local y = -global X
_TCOL = np.zeros((6, 6))
for _o in (0, 3):
    _TCOL[_o, _o + 1] = 1.0
    _TCOL[_o + 1, _o] = -1.0
    _TCOL[_o + 2, _o + 2] = 1.0


def solve_frame(xs, zs, col, beam, lateral, joint_loads=None) -> FrameResult:
    """Solve the frame for one or several load cases.

    ``col`` and ``beam`` are dicts of arrays: columns (n, m): ``EI EA GAs fa fb ra rb``; beams
    (n, m-1): ``EI GAs fa fb ra rb`` and optionally ``q`` (n, m-1, ncase) uniform downward load. ``lateral``
    (n, ncase) floor forces (N), ``joint_loads`` (n, m, ncase) downward joint forces (N).
    Unlisted flexibilities default to rigid springs; ``GAs = inf`` means no shear deformation.
    """
    xs = np.asarray(xs, float)
    zs = np.asarray(zs, float)
    m = xs.size
    n = zs.size - 1
    lateral = np.asarray(lateral, float)
    if lateral.ndim == 1:
        lateral = lateral[:, None]
    ncase = lateral.shape[1]
    nd = n + 2 * n * m
    FIX = nd

    # level-major numbering (u, then v and theta of each joint) keeps the matrix banded
    stride = 1 + 2 * m

    def vdof(level, j):
        return np.where(level > 0, (level - 1) * stride + 1 + 2 * j, FIX)

    def rdof(level, j):
        return np.where(level > 0, (level - 1) * stride + 2 + 2 * j, FIX)

    def udof(level):
        return np.where(level > 0, (level - 1) * stride, FIX)

    # columns: storey i (1..n) between level i-1 and i at line j
    li, lj = np.meshgrid(np.arange(1, n + 1), np.arange(m), indexing="ij")
    li, lj = li.ravel(), lj.ravel()
    Lc = (zs[li] - zs[li - 1])
    rac = col.get("ra", np.zeros((n, m))).ravel()
    rbc = col.get("rb", np.zeros((n, m))).ravel()
    kc = _member_k(Lc - rac - rbc, col["EI"].ravel(),
                   col.get("GAs", np.full((n, m), np.inf)).ravel(),
                   col.get("fa", np.zeros((n, m))).ravel(), col.get("fb", np.zeros((n, m))).ravel())
    Kc_loc, Rc, Bc = _local_stiffness(Lc, col["EA"].ravel(), kc, rac, rbc)
    Kc = np.einsum("ji,ejk,kl->eil", _TCOL, Kc_loc, _TCOL)
    dc = np.stack([udof(li - 1), vdof(li - 1, lj), rdof(li - 1, lj),
                   udof(li), vdof(li, lj), rdof(li, lj)], axis=1)
    # beams: level i (1..n), bay j between line j and j+1
    bi, bj = np.meshgrid(np.arange(1, n + 1), np.arange(m - 1), indexing="ij")
    bi, bj = bi.ravel(), bj.ravel()
    Lb = xs[bj + 1] - xs[bj]
    rab = beam.get("ra", np.zeros((n, m - 1))).ravel()
    rbb = beam.get("rb", np.zeros((n, m - 1))).ravel()
    kb = _member_k(Lb - rab - rbb, beam["EI"].ravel(),
                   beam.get("GAs", np.full((n, m - 1), np.inf)).ravel(),
                   beam.get("fa", np.zeros((n, m - 1))).ravel(),
                   beam.get("fb", np.zeros((n, m - 1))).ravel())
    # axial: rigid diaphragm, no deformation
    Kb, Rb, Bb = _local_stiffness(Lb, np.zeros_like(Lb), kb, rab, rbb)
    db = np.stack([udof(bi), vdof(bi, bj), rdof(bi, bj),
                   udof(bi), vdof(bi, bj + 1), rdof(bi, bj + 1)], axis=1)
    K = np.zeros((nd + 1, nd + 1))
    for Ke, de in ((Kc, dc), (Kb, db)):
        np.add.at(K, (de[:, :, None], de[:, None, :]), Ke)
    P = np.zeros((nd + 1, ncase))
    P[udof(np.arange(1, n + 1))] += lateral
    fef = np.zeros((Lb.size, 6, ncase))     # at the nodes
    fefx = np.zeros((Lb.size, 4, ncase))    # at the ends of the flexible part (v, M, v, M)
    if "q" in beam:
        q = np.asarray(beam["q"], float).reshape(Lb.size, -1) * np.ones((1, ncase))
        Lf = (Lb - rab - rbb)[:, None]
        fefx[:, 0] = fefx[:, 2] = q * Lf / 2
        fefx[:, 1] = q * Lf ** 2 / 12
        fefx[:, 3] = -fefx[:, 1]
        # transfer to the nodes through the rigid zones, plus the rigid zones' own load
        a, b = rab[:, None], rbb[:, None]
        fef[:, 1] = fefx[:, 0] + q * a
        fef[:, 2] = fefx[:, 1] + a * fefx[:, 0] + q * a * a / 2
        fef[:, 4] = fefx[:, 2] + q * b
        fef[:, 5] = fefx[:, 3] - b * fefx[:, 2] - q * b * b / 2
        np.add.at(P, db, -fef)
    if joint_loads is not None:
        jl = np.asarray(joint_loads, float).reshape(n, m, -1) * np.ones((1, 1, ncase))
        for lev in range(1, n + 1):
            P[vdof(lev, np.arange(m))] -= jl[lev - 1]
    Kf = np.ascontiguousarray(K[:nd, :nd])
    X = np.zeros((nd + 1, ncase))
    X[:nd] = P[:nd]
    if not _band_cholesky_solve(Kf, X[:nd], 4 * m + 2):
        raise ValueError("frame stiffness matrix is not positive definite (an unstable frame: "
                         "check member stiffnesses)")
    # member end forces: moments at the ends of the flexible parts (where the springs are)
    qc = np.einsum("ij,ejc->eic", _TCOL, X[dc])
    fc = np.einsum("eij,ejc->eic", Kc_loc, qc)
    idx = np.array([1, 2, 4, 5])
    mc = np.einsum("eij,ejk,ekl,elc->eic", kc, Bc, Rc, qc[:, idx])
    qb = X[db]
    mb = np.einsum("eij,ejk,ekl,elc->eic", kb, Bb, Rb, qb[:, idx]) + fefx[:, [1, 3]]
    fb = np.einsum("eij,ejc->eic", Kb, qb) + fef
    col_m = mc.reshape(n, m, 2, ncase)
    col_v = (-fc[:, 4]).reshape(n, m, ncase)  # local y = -X: force on the top end along +X
    col_n = (-fc[:, 3]).reshape(n, m, ncase)  # axial force at the top, compression positive
    beam_m = mb.reshape(n, m - 1, 2, ncase)
    beam_v = np.stack([fb[:, 1], fb[:, 4]], axis=1).reshape(n, m - 1, 2, ncase)
    return FrameResult(X[udof(np.arange(1, n + 1))], col_m, col_v, col_n, beam_m, beam_v)


@njit(cache=True)
def _band_cholesky_solve(K, B, bw):
    """Solve K X = B in place (B overwritten) for a symmetric positive definite K whose nonzeros
    lie within ``bw`` of the diagonal (Cholesky on the band; no BLAS threads). False if not SPD."""
    n = K.shape[0]
    for j in range(n):
        i0 = max(0, j - bw)
        s = K[j, j]
        for k in range(i0, j):
            s -= K[j, k] * K[j, k]
        if s <= 0.0:
            return False
        d = np.sqrt(s)
        K[j, j] = d
        for i in range(j + 1, min(n, j + bw + 1)):
            t = K[i, j]
            for k in range(max(0, i - bw), j):
                t -= K[i, k] * K[j, k]
            K[i, j] = t / d
    for c in range(B.shape[1]):
        for i in range(n):
            t = B[i, c]
            for k in range(max(0, i - bw), i):
                t -= K[i, k] * B[k, c]
            B[i, c] = t / K[i, i]
        for i in range(n - 1, -1, -1):
            t = B[i, c]
            for k in range(i + 1, min(n, i + bw + 1)):
                t -= K[k, i] * B[k, c]
            B[i, c] = t / K[i, i]
    return True
