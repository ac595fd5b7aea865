"""Member-level One Component Model: the designed frame itself, integrated in time (numba).

The model (the study's SRA, Appendix: beams with bending and shear springs, columns with bending,
axial and shear springs; Giberson 1967; Takeda et al. 1970):

* **Frames.** Per building and principal direction one planar frame: the parallel frames of that
  direction lumped into one (rigid floor diaphragm; the doubly symmetric column grid of
  :mod:`solvers.ocm.design` does not twist under a uniform ground motion, so the two directions
  are independent frames excited by the two components of the ground acceleration in building
  axes). Chosen over one 3D frame because the springs are uniaxial (one-component: no biaxial
  interaction to represent) and because a lumped planar frame has ``n (1 + 2 m)`` degrees of
  freedom (``m`` column lines) instead of ``n (1 + 5 m_x m_y)``: the city-scale run stays cheap.
  Degrees of freedom and sign conventions as :mod:`solvers.ocm.frame` (X horizontal, Z up,
  rotations counter-clockwise; per floor one horizontal displacement, per joint a vertical
  displacement and a rotation; the base fixed).
* **Members.** Each member is an elastic element (``EI``) of flexible length ``L_f`` between
  rigid joint zones ``r_a, r_b``, with a flexural spring at each end and a shear spring in series
  (Takeda springs, :mod:`solvers.ocm.takeda`), columns also with an elastic axial spring
  ``EA / L``. Basic deformations: the end rotations relative to the chord of the flexible part,
  ``phi = (phi_a, phi_b)``; they are the sum of the elastic element's (``M = K_e phi_e``,
  ``K_e = EI / L_f [[4, 2], [2, 4]]``), the end springs' rotations ``theta_a, theta_b`` and the
  shear spring's drift ``delta / L_f`` (on both ends), with ``M_a = F_a(theta_a)``,
  ``M_b = F_b(theta_b)``, ``(M_a + M_b) / L_f = F_s(delta)``. The element state is found by
  Newton iterations on ``(theta_a, theta_b, delta)`` from the committed spring states; its
  tangent is the inverse of the series flexibility.
* **Springs** (from the skeleton of :mod:`solvers.ocm.design`, lumped by summing the parallel
  members): flexural springs trilinear Takeda -- stiff (``100 x 6 EI / L_f``, the elastic element
  stiffened by 100/99 so that the member keeps its elastic antisymmetric stiffness) up to the
  cracking moment ``M_c``, then to ``M_y`` at the yield rotation ``theta_y`` (Sugano's ``alpha_y``), then
  ``k_post``; for a lumped group of members with different ``theta_y`` the lumped yield rotation
  is the one of the summed secant stiffnesses, ``sum M_y / sum (M_y / theta_y)``. Shear springs
  Takeda with ``k_s``, ``Q_c``, ``Q_su`` at ``gamma_u L_f`` as in the storey springs.
* **Loads.** Gravity first: the beams' uniform floor load (fixed-end forces of the flexible part,
  the rigid zones' own load) in a static nonlinear analysis; the column axial forces then follow
  from gravity and, during shaking, from overturning (vertical joint displacements). P-Delta: the
  storey weight above times the storey drift over the storey height on the floor displacements.
  The spring strengths stay those of the long-term axial force (no M-N interaction in time).
* **Time integration.** Newmark average acceleration with full Newton iterations (tangent of all
  springs, banded LDL^T solve of the frame's effective stiffness, refactored only when a member
  tangent or the step changed: the same iterates as refactoring every time), mass on the floor
  displacements, damping ``a_0 M + a_1 K_0`` (``K_0`` the initial stiffness; stiffness-proportional
  or Rayleigh as :class:`solvers.ocm.storey.SolverOptions`), record steps split into sub-steps and
  retried with twice as many when Newton fails (as :mod:`solvers.ocm.kernel`).

Outputs as the storey chain (drift maxima at every solver step, floor histories) plus, per member
end spring and shear spring, the largest deformation and the time it first reached yield
(flexural) or its ultimate strength (shear): the hinge sequence.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from solvers.ocm.kernel import measures_over_substeps
from solvers.ocm.takeda import D as S_D, F as S_F, KT, NPARAM, NSTATE, init_state, takeda_params, walk

# the same function compiled into the member loop (numba inlines it at the call)
walk_inline = njit(cache=True, inline="always")(walk.py_func)

G = 9.80665
COLUMN, BEAM = 0, 1
RIGID_FACTOR = 100.0  # flexural spring stiffness before cracking / (6 EI / L_f)
# The elastic element is made stiffer by RF / (RF - 1) so that element + stiff end springs keep the
# member's elastic stiffness in antisymmetric bending exactly; a stiffer spring (1e4) makes the
# Newton iterations at cracking fail often (the stiffness drops 1e4-fold at one point).
EI_COMP = RIGID_FACTOR / (RIGID_FACTOR - 1.0)
# full Newton steps of a member's local iteration before they are halved (element_basic); a
# converging local iteration needs 2-5
FULL_LOCAL_STEPS = 20


# DOF numbering of a frame of m column lines: floor by floor (``stride = 1 + 2 m`` DOFs each), in a
# floor the vertical and rotation of lines 0 .. m//2 - 1, the floor's sway, then those of lines
# m//2 .. m - 1. The sway couples to every line of the floors below and above; in the middle of
# its floor it spans stride + max(p, 2 m - p) rows instead of 2 stride - 1 at the floor's start,
# which makes the band ~3 m wide instead of ~4 m (the factorisation's cost goes with its square).
@njit(cache=True, inline="always")
def sway_pos(m):
    """Position of the floor's sway DOF within its block of ``1 + 2 m``."""
    return 2 * (m // 2)


@njit(cache=True, inline="always")
def band_cols(m):
    """Columns of the lower band storage of a frame of ``m`` lines (largest offset + 1)."""
    ps = sway_pos(m)
    return 2 * m + 2 + max(ps, 2 * m - ps)


def line_dof(lev, j, m):
    """Frame-local DOF of the vertical displacement of line ``j`` at floor ``lev`` (its rotation
    is the next one); -1 at the ground."""
    if lev <= 0:
        return -1
    return (lev - 1) * (1 + 2 * m) + 2 * j + (1 if j >= m // 2 else 0)


# ------------------------------------------------------------------------------ model assembly
@dataclass
class MemberModel:
    """All planar frames of many buildings, packed (frame ``f = 2 b + d``: building b, axis d).

    Per frame: ``n`` floors, ``m`` column lines, DOFs ``dof_off[f]:dof_off[f+1]`` (level-major;
    within a floor the sway in the middle: :func:`sway_pos`, :func:`line_dof`), elements
    ``el_off[f]:el_off[f+1]`` (columns of every storey, then beams of every floor), floors
    ``s_off[b]:s_off[b+1]`` (shared by both frames).
    """

    bid: np.ndarray          # (nb,)
    angle: np.ndarray        # (nb,) rad
    s_off: np.ndarray        # (nb+1,) storey offsets
    height: np.ndarray       # (nj,) storey heights, m
    mass: np.ndarray         # (nj,) floor masses, kg
    weight_above: np.ndarray  # (nj,) N
    n_lines: np.ndarray      # (2 nb,) m per frame
    dof_off: np.ndarray      # (2 nb + 1,)
    el_off: np.ndarray       # (2 nb + 1,)
    el_kind: np.ndarray      # (ne,) 0 column, 1 beam
    el_dofs: np.ndarray      # (ne, 6) frame-local DOF of (X, Z, theta) at a and b; -1 fixed
    el_geom: np.ndarray      # (ne, 6) Lf, ra, rb, EI, EA/L, q (downward load on the beam, N/m)
    el_level: np.ndarray     # (ne,) storey (columns) / floor (beams), from 1
    el_line: np.ndarray      # (ne,) column line / bay index
    springs: np.ndarray      # (ne, 3, NPARAM) end a, end b, shear (rigid: zeros)

    @property
    def nb(self):
        return self.bid.size


def _lumped_members(sk, d):
    """Per-line sums of the skeleton's members in direction ``d`` (0: x frames, 1: y frames)."""
    mem = sk.members
    n = sk.n
    lines = sk.xs if d == 0 else sk.ys
    m = len(lines)
    key = (mem["ix"] if d == 0 else mem["iy"]).astype(int)
    s = mem["level"].astype(int) - 1
    kind = mem["kind"].astype(int)
    Lf = mem["L"] - mem["ra"] - mem["rb"]
    EI = mem["E"] * mem["I"]
    out = {}
    for name, sel, shape in (("col", kind == 0, (n, m)), ("beam", kind == 1 + d, (n, m - 1))):
        ii, jj = s[sel], key[sel]
        acc = {k: np.zeros(shape) for k in ("EI", "EA_L", "Mc", "My", "ky_sec", "kpost", "ks",
                                             "Qc", "Qsu", "count")}
        for k, v in (("EI", EI[sel]), ("EA_L", mem["ka"][sel]), ("Mc", mem["Mc"][sel]),
                     ("My", mem["My"][sel]), ("ky_sec", mem["My"][sel] / mem["theta_y"][sel]),
                     ("kpost", mem["k_post"][sel]), ("ks", mem["ks"][sel]),
                     ("Qc", mem["Qc"][sel]), ("Qsu", mem["Qsu"][sel]),
                     ("count", np.ones(sel.sum()))):
            np.add.at(acc[k], (ii, jj), v)
        for k, src in (("ra", mem["ra"]), ("rb", mem["rb"]), ("Lf", Lf),
                       ("gamma_u", mem["gamma_u"])):
            acc[k] = np.zeros(shape)
            np.maximum.at(acc[k], (ii, jj), src[sel])
        out[name] = acc
    return out


def _flexural_spring(EI, Lf, Mc, My, ky_sec, kpost):
    """Takeda parameters of a lumped end spring (module docstring)."""
    k0 = RIGID_FACTOR * 6.0 * EI / Lf
    dc = Mc / k0
    dy = My / ky_sec + My / k0
    k1 = (My - Mc) / (dy - dc)
    return takeda_params(dc, Mc, dy, My, min(kpost, 0.5 * k1))


def _shear_spring(ks, Qc, Qsu, gamma_u, Lf, post_ratio):
    dc = Qc / ks
    du = max(gamma_u * Lf, 2.0 * Qsu / ks)
    k1 = (Qsu - Qc) / (du - dc)
    return takeda_params(dc, Qc, du, Qsu, min(post_ratio * ks, 0.5 * k1))


def build_member_model(skeletons, cfg) -> MemberModel:
    """Pack the designed skeletons (:class:`solvers.ocm.design.Skeleton`) into planar frames.

    ``cfg``: the design config (floor weight for the beams' gravity load, shear post-yield ratio).
    """
    s_off, n_lines, dof_off, el_off = [0], [], [0], [0]
    parts = {k: [] for k in ("height", "mass", "weight_above", "kind", "dofs", "geom", "level",
                             "line", "springs")}
    for sk in skeletons:
        n = sk.n
        h = float(sk.storey["h"][0])
        parts["height"].append(np.full(n, h))
        parts["mass"].append(np.asarray(sk.storey["mass"], float))
        parts["weight_above"].append(np.asarray(sk.storey["weight_above"], float))
        s_off.append(s_off[-1] + n)
        rho = min(sk.area / (sk.lx * sk.ly), 1.0)
        for d in range(2):
            lines = np.asarray(sk.xs if d == 0 else sk.ys, float)
            perp = np.asarray(sk.ys if d == 0 else sk.xs, float)
            m = lines.size
            stride = 1 + 2 * m
            lm = _lumped_members(sk, d)
            # two-way slab, even split: the lumped beam of a bay carries half the panel loads
            trib = np.zeros(perp.size)
            trib[:-1] += 0.5 * np.diff(perp)
            trib[1:] += 0.5 * np.diff(perp)
            q_line = 0.5 * rho * cfg.floor_weight * trib.sum()

            def u(lev):
                return (lev - 1) * stride + sway_pos(m) if lev > 0 else -1

            def v(lev, j):
                return line_dof(lev, j, m)

            def r(lev, j):
                return line_dof(lev, j, m) + 1 if lev > 0 else -1

            c = lm["col"]
            for i in range(n):
                for j in range(m):
                    Lf = h - c["ra"][i, j] - c["rb"][i, j]
                    parts["kind"].append(COLUMN)
                    parts["dofs"].append([u(i), v(i, j), r(i, j), u(i + 1), v(i + 1, j),
                                          r(i + 1, j)])
                    parts["geom"].append([Lf, c["ra"][i, j], c["rb"][i, j],
                                          c["EI"][i, j] * EI_COMP, c["EA_L"][i, j], 0.0])
                    parts["level"].append(i + 1)
                    parts["line"].append(j)
                    fl = _flexural_spring(c["EI"][i, j], Lf, c["Mc"][i, j], c["My"][i, j],
                                          c["ky_sec"][i, j], c["kpost"][i, j])
                    parts["springs"].append([fl, fl, _shear_spring(
                        c["ks"][i, j], c["Qc"][i, j], c["Qsu"][i, j], c["gamma_u"][i, j], Lf,
                        cfg.shear_post_ratio)])
            bm = lm["beam"]
            for i in range(n):
                for j in range(m - 1):
                    L = lines[j + 1] - lines[j]
                    Lf = L - bm["ra"][i, j] - bm["rb"][i, j]
                    parts["kind"].append(BEAM)
                    parts["dofs"].append([u(i + 1), v(i + 1, j), r(i + 1, j), u(i + 1),
                                          v(i + 1, j + 1), r(i + 1, j + 1)])
                    parts["geom"].append([Lf, bm["ra"][i, j], bm["rb"][i, j],
                                          bm["EI"][i, j] * EI_COMP, 0.0, q_line])
                    parts["level"].append(i + 1)
                    parts["line"].append(j)
                    fl = _flexural_spring(bm["EI"][i, j], Lf, bm["Mc"][i, j], bm["My"][i, j],
                                          bm["ky_sec"][i, j], bm["kpost"][i, j])
                    parts["springs"].append([fl, fl, _shear_spring(
                        bm["ks"][i, j], bm["Qc"][i, j], bm["Qsu"][i, j], bm["gamma_u"][i, j],
                        Lf, cfg.shear_post_ratio)])
            n_lines.append(m)
            dof_off.append(dof_off[-1] + n * stride)
            el_off.append(el_off[-1] + n * m + n * (m - 1))
    return MemberModel(
        np.array([sk.bid for sk in skeletons], np.int64),
        np.array([sk.angle for sk in skeletons], float), np.array(s_off, np.int64),
        np.concatenate(parts["height"]), np.concatenate(parts["mass"]),
        np.concatenate(parts["weight_above"]), np.array(n_lines, np.int64),
        np.array(dof_off, np.int64), np.array(el_off, np.int64),
        np.array(parts["kind"], np.int64), np.array(parts["dofs"], np.int64),
        np.array(parts["geom"], float), np.array(parts["level"], np.int64),
        np.array(parts["line"], np.int64), np.ascontiguousarray(np.array(parts["springs"], float)))


# --------------------------------------------------------------------------- element routines
@njit(cache=True)
def _local_from_global(kind, ug, ul):
    """Local (x along the member, y, theta) end displacements from global (X, Z, theta)."""
    for o in (0, 3):
        if kind == COLUMN:  # local x = Z, local y = -X
            ul[o] = ug[o + 1]
            ul[o + 1] = -ug[o]
        else:
            ul[o] = ug[o]
            ul[o + 1] = ug[o + 1]
        ul[o + 2] = ug[o + 2]


@njit(cache=True)
def _global_from_local(kind, fl, fg):
    for o in (0, 3):
        if kind == COLUMN:  # transpose of the rotation above
            fg[o] = -fl[o + 1]
            fg[o + 1] = fl[o]
        else:
            fg[o] = fl[o]
            fg[o + 1] = fl[o + 1]
        fg[o + 2] = fl[o + 2]


@njit(cache=True)
def _chord_map(Lf, ra, rb, A):
    """A (2, 4): end rotations relative to the chord of the flexible part from local
    (v_a, theta_a, v_b, theta_b) -- rigid zones ``ra, rb`` at the ends (see frame.py's R, B)."""
    A[0, 0] = 1.0 / Lf
    A[0, 1] = 1.0 + ra / Lf
    A[0, 2] = -1.0 / Lf
    A[0, 3] = rb / Lf
    A[1, 0] = 1.0 / Lf
    A[1, 1] = ra / Lf
    A[1, 2] = -1.0 / Lf
    A[1, 3] = 1.0 + rb / Lf


@njit(cache=True, inline="always")
def _solve3(J00, J01, J02, J11, J12, J22, r0, r1, r2, a0, a1, a2):
    """Solve the active part of the symmetric 3x3 system J x = r (Gauss, no pivoting: J is SPD);
    inactive unknowns (``a* False``) are 0. Scalars in and out (no arrays: this runs for every
    member in every iteration); the inactive rows are padded with the identity, which leaves the
    active part's arithmetic exactly that of eliminating it alone."""
    if not a0:
        J00, J01, J02, r0 = 1.0, 0.0, 0.0, 0.0
    if not a1:
        J01, J11, J12, r1 = 0.0, 1.0, 0.0, 0.0
    if not a2:
        J02, J12, J22, r2 = 0.0, 0.0, 1.0, 0.0
    f1 = J01 / J00
    m11 = J11 - f1 * J01
    m12 = J12 - f1 * J02
    m13 = r1 - f1 * r0
    f2 = J02 / J00
    m21 = J12 - f2 * J01
    m22 = J22 - f2 * J02
    m23 = r2 - f2 * r0
    g = m21 / m11
    m22 -= g * m12
    m23 -= g * m13
    x2 = m23 / m22
    x1 = (m13 - m12 * x2) / m11
    x0 = (r0 - J01 * x1 - J02 * x2) / J00
    return x0, x1, x2


@njit(cache=True, inline="always")
def _spring_trial(p, s, t, c, d, fresh):
    """Force, tangent and ``fresh`` of spring ``c`` at deformation ``d`` from its committed state
    ``s[c]``; the trial state goes to ``t[c]``. At the committed deformation itself, while no
    trial has been walked (``fresh`` False), the walk would stop at once with the committed force
    and tangent: then nothing is walked or copied (the caller copies the committed state to
    ``t[c]`` if the iteration ends there). Otherwise ``t[c]`` is walked from ``s[c]``: ``fresh``."""
    if not fresh and d == s[c, S_D]:
        return s[c, S_F], s[c, KT], False
    t[c, :] = s[c, :]
    f = walk_inline(p[c], t[c], d)
    return f, t[c, KT], True


@njit(cache=True, inline="always")
def element_basic(Lf, EI, M0a, M0b, p, s, t, tw, y, phia, phib, mscale):
    """End moments and 2x2 basic tangent of one member for chord rotations ``phia, phib``.

    ``p`` (3, NPARAM) springs (end a, end b, shear), ``s`` (3, NSTATE) committed states, ``t``
    trial states (out), ``tw`` (3,) out: whether ``t[c]`` holds spring ``c``'s walked trial
    state (False: the trial state is the committed one, ``t[c]`` not written), ``y`` (3,) spring
    deformations (in: starting guess, out: solution). Returns (Ma, Mb, k11, k12, k22, converged).
    """
    k11 = 4.0 * EI / Lf
    k12 = 2.0 * EI / Lf
    act0 = p[0, 0] > 0.0
    act1 = p[1, 0] > 0.0
    act2 = p[2, 0] > 0.0
    kt0 = kt1 = kt2 = 0.0
    f0 = f1 = f2 = 0.0
    ok = False
    Ma = 0.0
    Mb = 0.0
    ks_ = k11 + k12
    fr0 = fr1 = fr2 = False  # t[c] holds a walked trial state
    for it in range(60):
        ea = phia - y[0] - y[2] / Lf
        eb = phib - y[1] - y[2] / Lf
        Ma = k11 * ea + k12 * eb + M0a
        Mb = k12 * ea + k11 * eb + M0b
        V = (Ma + Mb) / Lf
        if act0:
            f0, kt0, fr0 = _spring_trial(p, s, t, 0, y[0], fr0)
        if act1:
            f1, kt1, fr1 = _spring_trial(p, s, t, 1, y[1], fr1)
        if act2:
            f2, kt2, fr2 = _spring_trial(p, s, t, 2, y[2], fr2)
        r0 = (Ma - f0) if act0 else 0.0
        r1 = (Mb - f1) if act1 else 0.0
        r2 = (V - f2) * Lf if act2 else 0.0
        err = max(abs(r0), abs(r1), abs(r2))
        if err <= 1e-10 * mscale:
            ok = True
            break
        # residual R = (element force) - (spring force); -dR/dy = J (symmetric positive), so
        # the Newton step solves J dy = R (shear row in force units)
        d0, d1, d2 = _solve3(k11 + kt0, k12, ks_ / Lf, k11 + kt1, ks_ / Lf,
                             2.0 * ks_ / (Lf * Lf) + kt2, r0, r1, r2 / Lf, act0, act1, act2)
        if it < FULL_LOCAL_STEPS:
            y[0] += d0
            y[1] += d1
            y[2] += d2
        else:
            # Takeda springs are piecewise linear: where the solution sits next to a kink (a
            # cracking or zero-force point) full Newton steps can jump between the two branches
            # for ever (a period-2 cycle); halved steps leave the cycle and converge
            y[0] += 0.5 * d0
            y[1] += 0.5 * d1
            y[2] += 0.5 * d2
    # springs that ended where they were committed: their trial state is the committed one,
    # which a commit need not copy
    tw[0] = fr0
    tw[1] = fr1
    tw[2] = fr2
    # tangent: inverse of the series flexibility
    c = Lf / (6.0 * EI)
    f11 = 2.0 * c
    f12 = -c
    f22 = 2.0 * c
    if act0:
        f11 += 1.0 / kt0
    if act1:
        f22 += 1.0 / kt1
    if act2:
        cs = 1.0 / (kt2 * Lf * Lf)
        f11 += cs
        f22 += cs
        f12 += cs
    det = f11 * f22 - f12 * f12
    return Ma, Mb, f22 / det, -f12 / det, f11 / det, ok


# ------------------------------------------------------------------------------- frame routines
@njit(cache=True)
def _perm(kind, i):
    """Global component (0 X, 1 Z, 2 theta) and sign of local component ``i`` (0-5)."""
    o = 3 * (i // 3)
    c = i - o
    if kind == COLUMN:
        if c == 0:
            return o + 1, 1.0
        if c == 1:
            return o, -1.0
    return i, 1.0


@njit(cache=True, inline="always")
def _predict_springs(p, s, t, tw, y, kt, Lf, phia, phib):
    """Starting guess of a member's spring deformations ``y`` (3,) at chord rotations
    ``phia, phib``, from the solution ``y`` of its last evaluation at ``kt[3], kt[4]`` and that
    solution's tangents (basic ``kt[0:3]``, springs' in ``t`` where walked (``tw``), else ``s``):
    the end moments change by ``K_b dphi`` and each spring takes its share of it with its own
    tangent (the linearised state determination of a series system; Spacone, Filippou & Taucer
    1996, Earthq. Eng. Struct. Dyn. 25(7), the element's deformation increments from its last
    flexibility). Exact while every spring stays on its branch, so the local iteration then
    converges at its first check (one walk per spring instead of two); elsewhere it is only a
    better start. A spring whose tangent is not positive keeps its deformation. ``kt[3]`` NaN:
    no prediction (the last evaluation belongs to a failed step, not to ``y``:
    :func:`_frame_step`)."""
    if np.isnan(kt[3]):
        return
    dpa = phia - kt[3]
    dpb = phib - kt[4]
    if dpa == 0.0 and dpb == 0.0:
        return
    dMa = kt[0] * dpa + kt[1] * dpb
    dMb = kt[1] * dpa + kt[2] * dpb
    for c in range(3):
        if p[c, 0] <= 0.0:
            continue
        k = t[c, KT] if tw[c] else s[c, KT]
        if k > 0.0:
            y[c] += (dMa if c == 0 else (dMb if c == 1 else (dMa + dMb) / Lf)) / k


@njit(cache=True, inline="always")
def _add_at(x, g, val):
    """x[g] += val unless g < 0 (a fixed DOF)."""
    if g >= 0:
        x[g] += val


@njit(cache=True)
def frame_forces(e0, e1, kind, dofs, geom, springs, st, tt, tw, yt, u, Fint, Kb, want_k,
                 mscale, n, stride, s0, pd, ktan):
    """Internal forces ``Fint`` (nd,) and banded tangent ``Kb`` (nd, bw+1) of one frame at ``u``.

    Elements ``e0:e1``; committed spring states ``st``, trial ``tt`` (out; ``tw`` (ne, 3) out:
    which of them were walked, :func:`element_basic`; :func:`commit_springs`), spring deformations
    ``yt`` (in: guess, out: solution). P-Delta: ``pd`` (nj,) = weight above / storey height,
    storeys ``s0:s0+n``. ``ktan`` (ne, 5): every element's basic tangent (k11, k12, k22) and the
    chord rotations (phi_a, phi_b) it was evaluated at (in: of the last evaluation, for the
    predictor of :func:`_predict_springs`; out),
    from which :func:`assemble_tangent` builds ``Kb`` (here when ``want_k``). Returns the number
    of elements whose local iteration did not converge.
    """
    Fint[:] = 0.0
    bad = 0
    # scalars, no arrays: this runs for every member in every iteration (an array allocated per
    # call cost ~10 % of the evaluation); the arithmetic is that of _local_from_global,
    # _chord_map and _perm term by term
    for e in range(e0, e1):
        k = kind[e]
        ga = dofs[e, 0]
        Xa = u[ga] if ga >= 0 else 0.0
        ga = dofs[e, 1]
        Za = u[ga] if ga >= 0 else 0.0
        ga = dofs[e, 2]
        Ta = u[ga] if ga >= 0 else 0.0
        ga = dofs[e, 3]
        Xb = u[ga] if ga >= 0 else 0.0
        ga = dofs[e, 4]
        Zb = u[ga] if ga >= 0 else 0.0
        ga = dofs[e, 5]
        Tb = u[ga] if ga >= 0 else 0.0
        if k == COLUMN:  # local x = Z, local y = -X
            xa, ya, xb, yb = Za, -Xa, Zb, -Xb
        else:
            xa, ya, xb, yb = Xa, Za, Xb, Zb
        Lf, ra, rb, EI, EAL, q = (geom[e, 0], geom[e, 1], geom[e, 2], geom[e, 3], geom[e, 4],
                                  geom[e, 5])
        A00 = 1.0 / Lf
        A01 = 1.0 + ra / Lf
        A02 = -1.0 / Lf
        A03 = rb / Lf
        A11 = ra / Lf
        A13 = 1.0 + rb / Lf
        phia = A00 * ya + A01 * Ta + A02 * yb + A03 * Tb
        phib = A00 * ya + A11 * Ta + A02 * yb + A13 * Tb
        M0 = q * Lf * Lf / 12.0
        _predict_springs(springs[e], st[e], tt[e], tw[e], yt[e], ktan[e], Lf, phia, phib)
        Ma, Mb, k11, k12, k22, ok = element_basic(Lf, EI, M0, -M0, springs[e], st[e], tt[e],
                                                  tw[e], yt[e], phia, phib, mscale)
        if not ok:
            bad += 1
        ktan[e, 0] = k11
        ktan[e, 1] = k12
        ktan[e, 2] = k22
        ktan[e, 3] = phia
        ktan[e, 4] = phib
        N = EAL * (xb - xa)
        f1 = A00 * Ma + A00 * Mb
        f2 = A01 * Ma + A11 * Mb
        f4 = A02 * Ma + A02 * Mb
        f5 = A03 * Ma + A13 * Mb
        if q != 0.0:  # fixed-end forces of the load not carried by the end moments
            f1 += q * Lf / 2.0 + q * ra
            f2 += ra * q * Lf / 2.0 + q * ra * ra / 2.0
            f4 += q * Lf / 2.0 + q * rb
            f5 += -rb * q * Lf / 2.0 - q * rb * rb / 2.0
        # back to global, in the order of the local components (beams add both ends' X to the
        # same floor sway)
        if k == COLUMN:  # global X = -local y, Z = local x
            _add_at(Fint, dofs[e, 1], -N)
            _add_at(Fint, dofs[e, 0], -f1)
            _add_at(Fint, dofs[e, 2], f2)
            _add_at(Fint, dofs[e, 4], N)
            _add_at(Fint, dofs[e, 3], -f4)
            _add_at(Fint, dofs[e, 5], f5)
        else:
            _add_at(Fint, dofs[e, 0], -N)
            _add_at(Fint, dofs[e, 1], f1)
            _add_at(Fint, dofs[e, 2], f2)
            _add_at(Fint, dofs[e, 3], N)
            _add_at(Fint, dofs[e, 4], f4)
            _add_at(Fint, dofs[e, 5], f5)
    # P-Delta on the floor displacements
    ps = sway_pos((stride - 1) // 2)
    for i in range(n):
        g = pd[s0 + i]
        if g == 0.0:
            continue
        ui = i * stride + ps
        d = u[ui] - (u[ui - stride] if i > 0 else 0.0)
        Fint[ui] -= g * d
        if i > 0:
            Fint[ui - stride] += g * d
    if want_k:
        assemble_tangent(e0, e1, kind, dofs, geom, ktan, Kb, n, stride, s0, pd)
    return bad


@njit(cache=True)
def assemble_tangent(e0, e1, kind, dofs, geom, ktan, Kb, n, stride, s0, pd):
    """The banded tangent ``Kb`` (nd, bw+1) of one frame from its elements' basic tangents
    ``ktan`` (:func:`frame_forces`), the axial springs and P-Delta."""
    Kb[:, :] = 0.0
    A = np.zeros((2, 4))
    Kl = np.zeros((6, 6))
    vidx = np.array([1, 2, 4, 5])
    for e in range(e0, e1):
        k = kind[e]
        Lf, ra, rb, EAL = geom[e, 0], geom[e, 1], geom[e, 2], geom[e, 4]
        _chord_map(Lf, ra, rb, A)
        k11 = ktan[e, 0]
        k12 = ktan[e, 1]
        k22 = ktan[e, 2]
        Kl[:, :] = 0.0
        Kl[0, 0] = EAL
        Kl[3, 3] = EAL
        Kl[0, 3] = -EAL
        Kl[3, 0] = -EAL
        for a in range(4):
            for b in range(4):
                Kl[vidx[a], vidx[b]] = (A[0, a] * (k11 * A[0, b] + k12 * A[1, b])
                                        + A[1, a] * (k12 * A[0, b] + k22 * A[1, b]))
        for i in range(6):
            gi, si = _perm(k, i)
            ri = dofs[e, gi]
            if ri < 0:
                continue
            for j in range(6):
                gj, sj = _perm(k, j)
                cj = dofs[e, gj]
                if cj < 0 or cj > ri:
                    continue
                Kb[ri, ri - cj] += si * sj * Kl[i, j]
    ps = sway_pos((stride - 1) // 2)
    for i in range(n):
        g = pd[s0 + i]
        if g == 0.0:
            continue
        ui = i * stride + ps
        Kb[ui, 0] -= g
        if i > 0:
            Kb[ui - stride, 0] -= g
            Kb[ui, stride] += g


@njit(cache=True)
def frame_envelope(e0, e1, dofs, n, stride, lo, hi):
    """Envelope of a frame's symmetric stiffness (elements ``e0:e1``, ``n`` floors of ``stride``
    DOFs): ``lo[i]`` the first column of row ``i``'s nonzeros, ``hi[j]`` the last row whose
    envelope reaches column ``j``. From the element connectivity (and the P-Delta coupling of the
    sways of adjacent floors), so it bounds every tangent of the frame. An LDL^T factor fills only
    within the envelope (George & Liu, Computer Solution of Large Sparse Positive Definite Systems,
    1981, ch. 4): loops bounded by it skip only terms that are exactly zero in the band, so the
    results equal the band loops' bit for bit, at ~60 % of the factor's work for the DOF order
    here (a floor's rows before its sway reach back one floor only; see :func:`sway_pos`)."""
    nd = lo.size
    for i in range(nd):
        lo[i] = i
        hi[i] = i
    for e in range(e0, e1):
        for a in range(6):
            ga = dofs[e, a]
            if ga < 0:
                continue
            for b in range(6):
                gb = dofs[e, b]
                if 0 <= gb < lo[ga]:
                    lo[ga] = gb
    ps = sway_pos((stride - 1) // 2)
    for i in range(1, n):
        r = i * stride + ps
        lo[r] = min(lo[r], r - stride)
    for i in range(nd):
        for j in range(lo[i], i):
            hi[j] = max(hi[j], i)


@njit(cache=True)
def band_ldl_factor(K, lo):
    """Factor the symmetric K in lower band storage (``K[i, k] = A[i, i - k]``) in place as
    L D L^T without pivoting, within its envelope ``lo`` (:func:`frame_envelope`). Returns False
    on a zero pivot.

    Row by row; ``w[j - lo[i]]`` holds ``L[i, j] D[j]`` of the row being factored, so each inner
    term is one product (Golub & Van Loan, Matrix Computations, 4th ed., Alg. 4.1.2 in band form,
    restricted to the envelope)."""
    n, wd = K.shape
    w = np.empty(wd)
    for i in range(n):
        j0 = lo[i]
        for j in range(j0, i):
            t = K[i, i - j]
            for kk in range(max(j0, lo[j]), j):
                t -= w[kk - j0] * K[j, j - kk]
            w[j - j0] = t
            K[i, i - j] = t / K[j, 0]
        d = K[i, 0]
        for kk in range(j0, i):
            d -= w[kk - j0] * K[i, i - kk]
        if d == 0.0 or not np.isfinite(d):
            return False
        K[i, 0] = d
    return True


@njit(cache=True)
def band_ldl_back(K, x, lo, hi):
    """Solve L D L^T y = x in place with the factor of :func:`band_ldl_factor` (envelope
    ``lo, hi``)."""
    n = K.shape[0]
    for i in range(n):
        t = x[i]
        for kk in range(lo[i], i):
            t -= K[i, i - kk] * x[kk]
        x[i] = t
    for i in range(n):
        x[i] /= K[i, 0]
    for i in range(n - 1, -1, -1):
        t = x[i]
        for kk in range(i + 1, hi[i] + 1):
            t -= K[kk, kk - i] * x[kk]
        x[i] = t


@njit(cache=True)
def band_ldl_solve(K, x, lo, hi):
    """Solve K y = x in place (x overwritten) for a symmetric K in lower band storage, K factored
    in place (:func:`band_ldl_factor`, :func:`band_ldl_back`). Returns False on a zero pivot."""
    if not band_ldl_factor(K, lo):
        return False
    band_ldl_back(K, x, lo, hi)
    return True


@njit(cache=True)
def band_matvec(K, x, y, lo):
    """y = A x for the symmetric A in lower band storage, envelope ``lo``."""
    n = K.shape[0]
    for i in range(n):
        y[i] = K[i, 0] * x[i]
    for i in range(n):
        for k in range(1, i - lo[i] + 1):
            j = i - k
            y[i] += K[i, k] * x[j]
            y[j] += K[i, k] * x[i]


# ------------------------------------------------------------------------------ time integration
@njit(cache=True)
def _frame_step(e0, e1, kind, dofs, geom, springs, st, tt, tw, y, yt, u, v, a, un, vn, an, ut,
                F, Kb, K0, lo, hi, mass_d, rr, vt, cv, dt, ag, a0, a1, n, stride, s0, pd, mscale,
                fscale, hscale, tol, max_iter, ktn, ktf, hfac, have):
    """One Newmark (average acceleration) step of one frame, full Newton; commits on success
    (True).

    ``have[0]`` True says that ``F`` and ``ktn`` already hold the internal forces and element
    tangents at the committed ``u`` and spring states: the converged evaluation of the last step,
    whose every member's local iteration converged. The first evaluation is then skipped, because
    it would repeat that one bit for bit (its spring walks start at their committed deformations
    and stop there: the same forces, the same tangents), which halves the evaluations of a step
    that converges in one Newton iteration. Set on return: True after a clean commit, else False.
    ``have[1]`` True says that ``cv`` holds ``K_0 v`` at the committed velocity (the last
    iteration's of a committed step): the first iteration's trial velocity is then ``-v`` and its
    damping product ``-cv``, exactly (negation is exact in floating point). Set on return: True
    after any commit. ``lo, hi``: the envelope of ``Kb`` and ``K0`` (:func:`frame_envelope`).

    The effective stiffness K_T + (4/dt^2 + 2 a0/dt) M + (2 a1/dt) K_0 is factored in ``Kb`` only
    when it changed: ``ktf`` (ne, 3) holds the element tangents it was built from and ``hfac[0]``
    its step (0: none); an iteration whose element tangents ``ktn`` and step equal those reuses the
    factor. The matrix would be the same bit for bit, so this is full Newton exactly (the same
    iterates), without its assembly and factorisation while no spring changes branch."""
    nd = u.size
    ps = sway_pos((stride - 1) // 2)
    c1 = 4.0 / (dt * dt)
    c2 = 2.0 / dt
    for i in range(nd):
        un[i] = u[i]
        vn[i] = v[i]
        an[i] = a[i]
        ut[i] = u[i]
    for e in range(e0, e1):
        for k in range(3):
            yt[e, k] = y[e, k]
    ok = False
    clean = True
    for it in range(max_iter + 1):
        if it > 0 or not have[0]:
            clean = frame_forces(e0, e1, kind, dofs, geom, springs, st, tt, tw, yt, ut, F, Kb,
                                 False, mscale, n, stride, s0, pd, ktn) == 0
        for i in range(nd):
            vt[i] = c2 * (ut[i] - un[i]) - vn[i]
        if it > 0 or not have[1]:
            band_matvec(K0, vt, cv, lo)
        else:  # ut = un: vt = -v, and cv held K0 v
            for i in range(nd):
                cv[i] = -cv[i]
        rmax = 0.0
        j = 0  # i % stride: the sway at ps, verticals and rotations alternating around it
        for i in range(nd):
            at = c1 * (ut[i] - un[i]) - 2.0 * c2 * vn[i] - an[i]
            r = -mass_d[i] * (ag + at) - a0 * mass_d[i] * vt[i] - a1 * cv[i] - F[i]
            rr[i] = r
            rot = (j % 2 == 1) if j < ps else (j > ps and j % 2 == 0)
            lim = tol * (hscale if rot else fscale)
            if abs(r) / lim > rmax:
                rmax = abs(r) / lim
            j += 1
            if j == stride:
                j = 0
        if rmax <= 1.0:
            ok = True
            break
        if it == max_iter:
            break
        same = hfac[0] == dt
        if same:
            for e in range(e0, e1):
                if ktn[e, 0] != ktf[e, 0] or ktn[e, 1] != ktf[e, 1] or ktn[e, 2] != ktf[e, 2]:
                    same = False
                    break
        if not same:
            assemble_tangent(e0, e1, kind, dofs, geom, ktn, Kb, n, stride, s0, pd)
            for i in range(nd):
                Kb[i, 0] += (c1 + c2 * a0) * mass_d[i]
            w = K0.shape[1]
            for i in range(nd):
                for k in range(w):
                    Kb[i, k] += c2 * a1 * K0[i, k]
            if not band_ldl_factor(Kb, lo):
                hfac[0] = 0.0
                break
            for e in range(e0, e1):
                for k in range(3):
                    ktf[e, k] = ktn[e, k]
            hfac[0] = dt
        band_ldl_back(Kb, rr, lo, hi)
        for i in range(nd):
            ut[i] += rr[i]
    have[0] = ok and clean
    have[1] = ok
    if not ok:
        # the last evaluation's tangents and chord rotations belong to the failed iterate, while
        # the next evaluation starts from the committed deformations: predicting from that
        # mismatch sent a member's local iteration astray, and one generated building then failed
        # every record step after its first failure (index 754 of bench_ocm's 1,000). The next
        # evaluation starts unpredicted and makes ktn consistent again.
        for e in range(e0, e1):
            ktn[e, 3] = np.nan
        return False
    commit_springs(e0, e1, st, tt, tw, y, yt)
    for i in range(nd):
        a[i] = c1 * (ut[i] - un[i]) - 2.0 * c2 * vn[i] - an[i]
        v[i] = c2 * (ut[i] - un[i]) - vn[i]
        u[i] = ut[i]
    return True


@njit(cache=True, inline="always")
def commit_springs(e0, e1, st, tt, tw, y, yt):
    """Commit the trial spring states and deformations of elements ``e0:e1`` (only the walked
    states are copied: the others are the committed ones)."""
    for e in range(e0, e1):
        for k in range(3):
            if tw[e, k]:
                st[e, k, :] = tt[e, k, :]
            y[e, k] = yt[e, k]


@njit(cache=True)
def static_gravity(e0, e1, kind, dofs, geom, springs, st, tt, y, yt, u, F, Kb, n, stride, s0,
                   pd, mscale, fscale, steps=4):
    """Gravity (the beams' loads) applied in ``steps`` increments, Newton to equilibrium;
    commits the spring states. Returns the final residual / fscale."""
    nd = u.size
    rr = np.zeros(nd)
    lo = np.empty(nd, np.int64)
    hi = np.empty(nd, np.int64)
    frame_envelope(e0, e1, dofs, n, stride, lo, hi)
    g0 = geom.copy()
    ktan = np.zeros((geom.shape[0], 5))
    tw = np.zeros((geom.shape[0], 3), np.bool_)
    res = 0.0
    for inc in range(1, steps + 1):
        for e in range(e0, e1):
            g0[e, 5] = geom[e, 5] * inc / steps
        for e in range(e0, e1):
            for k in range(3):
                yt[e, k] = y[e, k]
        for it in range(30):
            frame_forces(e0, e1, kind, dofs, g0, springs, st, tt, tw, yt, u, F, Kb, True, mscale,
                         n, stride, s0, pd, ktan)
            res = 0.0
            for i in range(nd):
                rr[i] = -F[i]
                res = max(res, abs(F[i]) / fscale)
            if res < 1e-10:
                break
            if not band_ldl_solve(Kb, rr, lo, hi):
                break
            for i in range(nd):
                u[i] += rr[i]
        commit_springs(e0, e1, st, tt, tw, y, yt)
    return res


@njit(parallel=True, cache=True)
def run_members(k0, k1, ag_e, ag_n, dt_rec, nsub, max_level, tol, max_iter, dec, s_off, cos_t,
                sin_t, height, pd, dof_off, el_off, n_lines, kind, dofs, geom, springs, st, y,
                U, V, Acc, mass_d, K0, band_off, a0, a1, fscale, tt, tw, yt, bs, by, hist,
                drift_max, drift_dir_max, roof_max, roof_dir_max, t_peak, u_peak, counts,
                spring_max, first_yield, ktn, ktf):
    """Advance every building from record step ``k0`` to ``k1`` (module docstring).

    Frame ``f = 2 b + d`` of building ``b`` holds DOFs ``dof_off[f]:dof_off[f+1]`` of ``U, V,
    Acc, mass_d`` and band rows ``band_off[f]:`` of ``K0`` (its initial tangent, (rows, wmax));
    ``spring_max`` (ne, 3) largest |deformation| of every spring, ``first_yield`` (ne, 3) the
    time its deformation first reached the yield (flexure) / ultimate (shear) point, -1 if never;
    ``tt, tw, yt`` trial and ``bs, by`` backup spring states and deformations (``tw``:
    :func:`frame_forces`), ``ktn, ktf`` element
    tangents now and of the cached factorisation (:func:`_frame_step`) (scratch, (ne, 3, ...);
    each building uses only its own rows).
    Other arguments as :func:`solvers.ocm.kernel.run_window`.
    """
    nb = s_off.size - 1
    for b in prange(nb):
        so = s_off[b]
        n = s_off[b + 1] - so
        ct = cos_t[b]
        stt = sin_t[b]
        htot = 0.0
        for i in range(n):
            htot += height[so + i]
        ndm = max(dof_off[2 * b + 1] - dof_off[2 * b], dof_off[2 * b + 2] - dof_off[2 * b + 1])
        wmax = max(band_cols(n_lines[2 * b]), band_cols(n_lines[2 * b + 1]))
        Kfull = np.empty((2, ndm, wmax))  # per direction: the cached factor (_frame_step)
        hfac = np.zeros(2)
        F = np.empty((2, ndm))  # per direction: the internal forces at u (_frame_step's have)
        cvs = np.empty((2, ndm))  # per direction: K0 v (_frame_step's have)
        have = np.zeros((2, 2), np.bool_)
        lo = np.empty((2, ndm), np.int64)  # per direction: the envelope (frame_envelope)
        hi = np.empty((2, ndm), np.int64)
        for d in range(2):
            f = 2 * b + d
            nd = dof_off[f + 1] - dof_off[f]
            frame_envelope(el_off[f], el_off[f + 1], dofs, n, 1 + 2 * n_lines[f], lo[d, :nd],
                           hi[d, :nd])
        un = np.empty(ndm)
        vn = np.empty(ndm)
        an = np.empty(ndm)
        ut = np.empty(ndm)
        rr = np.empty(ndm)
        vt = np.empty(ndm)
        bu = np.empty((3, ndm))
        traj = np.empty((2, n, nsub << max_level))
        ustart = np.empty((2, n))
        uxy = np.empty((2, n))
        m_used = np.zeros(2, np.int64)
        for k in range(k0, k1):
            gx0 = ct * ag_e[k] + stt * ag_n[k]
            gy0 = -stt * ag_e[k] + ct * ag_n[k]
            gx1 = ct * ag_e[k + 1] + stt * ag_n[k + 1]
            gy1 = -stt * ag_e[k + 1] + ct * ag_n[k + 1]
            ok_all = True
            mmax = 0
            lmax = 0
            for d in range(2):
                f = 2 * b + d
                d0 = dof_off[f]
                nd = dof_off[f + 1] - d0
                m = n_lines[f]
                stride = 1 + 2 * m
                e0 = el_off[f]
                e1 = el_off[f + 1]
                w = band_cols(m)
                ps = sway_pos(m)
                Kb = Kfull[d, :nd, :w]
                K0f = K0[band_off[f]:band_off[f] + nd, :w]
                u = U[d0:d0 + nd]
                v = V[d0:d0 + nd]
                a = Acc[d0:d0 + nd]
                md = mass_d[d0:d0 + nd]
                for i in range(n):
                    ustart[d, i] = u[i * stride + ps]
                g0 = gx0 if d == 0 else gy0
                g1 = gx1 if d == 0 else gy1
                level = 0
                done = 0
                msteps = nsub
                backed = False
                while True:
                    msteps = nsub * (1 << level)
                    h = dt_rec / msteps
                    if msteps > 1 and not backed:
                        # backup for retries, of the record step's start: taken only where a
                        # retry could need it (a failed single step commits nothing)
                        bu[0, :nd] = u
                        bu[1, :nd] = v
                        bu[2, :nd] = a
                        for e in range(e0, e1):
                            bs[e] = st[e]
                            by[e] = y[e]
                        backed = True
                    ok = True
                    done = 0
                    for js in range(msteps):
                        fr = (js + 1.0) / msteps
                        if not _frame_step(e0, e1, kind, dofs, geom, springs, st, tt, tw, y, yt,
                                           u, v, a, un[:nd], vn[:nd], an[:nd], ut[:nd],
                                           F[d, :nd], Kb, K0f, lo[d, :nd], hi[d, :nd], md, rr[:nd], vt[:nd],
                                           cvs[d, :nd], h, g0 + fr * (g1 - g0), a0[f], a1[f], n,
                                           stride, so, pd, fscale[b] * htot, fscale[b],
                                           fscale[b] * htot, tol, max_iter, ktn, ktf,
                                           hfac[d:d + 1], have[d]):
                            ok = False
                            break
                        for i in range(n):
                            traj[d, i, js] = u[i * stride + ps]
                        # hinge sequence: spring deformations at every solver step
                        tnow = (k + fr) * dt_rec
                        for e in range(e0, e1):
                            for c in range(3):
                                if springs[e, c, 0] <= 0.0:
                                    continue
                                ay = abs(y[e, c])
                                if ay > spring_max[e, c]:
                                    spring_max[e, c] = ay
                                if first_yield[e, c] < 0.0 and ay >= springs[e, c, 2]:
                                    first_yield[e, c] = tnow
                        done += 1
                    if ok or level >= max_level:
                        break
                    if msteps > 1:  # sub-steps before the failed one were committed
                        u[:] = bu[0, :nd]
                        v[:] = bu[1, :nd]
                        a[:] = bu[2, :nd]
                        for e in range(e0, e1):
                            st[e] = bs[e]
                            y[e] = by[e]
                    have[d, :] = False  # F was at the failed trial, cv at the old v
                    level += 1
                ok_all = ok_all and ok
                m_used[d] = msteps
                for jr in range(done, msteps):
                    for i in range(n):
                        traj[d, i, jr] = u[i * stride + ps]
                if msteps > mmax:
                    mmax = msteps
                if level > lmax:
                    lmax = level
            if not ok_all:
                counts[b, 0] += 1
            counts[b, 1] += mmax
            if lmax > counts[b, 2]:
                counts[b, 2] = lmax
            measures_over_substeps(b, n, so, k, dt_rec, m_used, ustart, traj, uxy, height, htot,
                                   ct, stt, drift_max, drift_dir_max, roof_max, roof_dir_max,
                                   t_peak, u_peak)
            if (k + 1) % dec == 0:
                io = (k + 1) // dec
                if io < hist.shape[2]:
                    for i in range(n):
                        j = so + i
                        hist[j, 0, io] = ct * uxy[0, i] - stt * uxy[1, i]
                        hist[j, 1, io] = stt * uxy[0, i] + ct * uxy[1, i]


# ------------------------------------------------------------------------------------ driver
@dataclass
class MemberResponse:
    """Result of :func:`simulate_members`: the storey-chain fields plus member springs."""

    time: np.ndarray
    disp: np.ndarray          # (nj, 2, nout) float32 floor displacements (CRS axes), m
    drift_max: np.ndarray
    drift_dir_max: np.ndarray
    roof_max: np.ndarray
    roof_dir_max: np.ndarray
    t_peak: np.ndarray
    u_peak: np.ndarray
    residual: np.ndarray      # (nj, 2) building axes, m
    counts: np.ndarray
    periods: np.ndarray       # (nb, 2, 3) s
    spring_max: np.ndarray    # (ne, 3) rad (flexural ends a, b), m (shear)
    first_yield: np.ndarray   # (ne, 3) s, -1: never
    gravity_residual: np.ndarray  # (2 nb,) static gravity residual / weight
    wall_s: float = 0.0


def _dense(Kb):
    n, w = Kb.shape
    K = np.zeros((n, n))
    for k in range(w):
        i = np.arange(k, n)
        K[i, i - k] = Kb[k:, k]
        K[i - k, i] = Kb[k:, k]
    return K


def frame_initial_state(model: MemberModel, p_delta=True):
    """Spring states after gravity, initial tangents and lateral periods of every frame."""
    ne = model.el_kind.size
    st = np.zeros((ne, 3, NSTATE))
    for e in range(ne):
        for c in range(3):
            init_state(model.springs[e, c], st[e, c])
    tt = st.copy()
    y = np.zeros((ne, 3))
    yt = y.copy()
    nd_all = int(model.dof_off[-1])
    U = np.zeros(nd_all)
    pd = model.weight_above / model.height if p_delta else np.zeros(model.mass.size)
    nf = model.n_lines.size
    K0s, lat_k, res = [], [], np.zeros(nf)
    for f in range(nf):
        b = f // 2
        n = int(model.s_off[b + 1] - model.s_off[b])
        so = int(model.s_off[b])
        m = int(model.n_lines[f])
        stride = 1 + 2 * m
        d0, d1 = int(model.dof_off[f]), int(model.dof_off[f + 1])
        e0, e1 = int(model.el_off[f]), int(model.el_off[f + 1])
        W = float(model.mass[so:so + n].sum() * G)
        H = float(model.height[so:so + n].sum())
        u = U[d0:d1]
        F = np.zeros(d1 - d0)
        Kb = np.zeros((d1 - d0, band_cols(m)))
        res[f] = static_gravity(e0, e1, model.el_kind, model.el_dofs, model.el_geom,
                                model.springs, st, tt, y, yt, u, F, Kb, n, stride, so,
                                np.zeros_like(pd), W * H, W)
        yt[:] = y
        frame_forces(e0, e1, model.el_kind, model.el_dofs, model.el_geom, model.springs, st, tt,
                     np.zeros((ne, 3), np.bool_), yt, u, F, Kb, True, W * H, n, stride, so,
                     np.zeros_like(pd), np.zeros((ne, 5)))
        K0s.append(Kb.copy())
        # lateral stiffness: static condensation of the massless joint DOFs
        K = _dense(Kb)
        li = np.arange(n) * stride + sway_pos(m)
        oi = np.setdiff1d(np.arange(d1 - d0), li)
        Kl = K[np.ix_(li, li)] - K[np.ix_(li, oi)] @ np.linalg.solve(K[np.ix_(oi, oi)],
                                                                     K[np.ix_(oi, li)])
        lat_k.append(Kl)
    return st, y, U, pd, K0s, lat_k, res


def simulate_members(model: MemberModel, ag_east, ag_north, dt, opt=None,
                     progress=None) -> MemberResponse:
    """Time history of every building's member-level frames (module docstring)."""
    import time as _time

    import numba

    from solvers.ocm.storey import prepare_run

    opt, ag_e, ag_n, nt, dec, nout = prepare_run(ag_east, ag_north, dt, opt)
    nb, nj, ne = model.nb, model.mass.size, model.el_kind.size
    st, y, U, pd, K0s, lat_k, gres = frame_initial_state(model, opt.p_delta)
    nf = 2 * nb
    wmax = max(k.shape[1] for k in K0s)
    band_off = np.concatenate([[0], np.cumsum([k.shape[0] for k in K0s])]).astype(np.int64)
    K0 = np.zeros((int(band_off[-1]), wmax))
    for f, k in enumerate(K0s):
        K0[band_off[f]:band_off[f + 1], :k.shape[1]] = k
    mass_d = np.zeros(U.size)
    a0 = np.zeros(nf)
    a1 = np.zeros(nf)
    periods = np.full((nb, 2, 3), np.nan)
    ct, stn = np.cos(model.angle), np.sin(model.angle)
    Acc = np.zeros(U.size)
    z = opt.damping_ratio
    for f in range(nf):
        b, d = divmod(f, 2)
        so, n = int(model.s_off[b]), int(model.s_off[b + 1] - model.s_off[b])
        m = int(model.n_lines[f])
        stride = 1 + 2 * m
        li = int(model.dof_off[f]) + np.arange(n) * stride + sway_pos(m)
        ms = model.mass[so:so + n]
        mass_d[li] = ms
        A = lat_k[f] / np.sqrt(np.outer(ms, ms))
        w2 = np.sort(np.linalg.eigvalsh(0.5 * (A + A.T)))
        if np.any(w2 <= 0):
            raise ValueError(f"building bid={model.bid[b]}: its frame along {'xy'[d]} has a "
                             "lateral stiffness matrix that is not positive definite")
        w = np.sqrt(w2)
        periods[b, d, :min(3, n)] = 2 * np.pi / w[:3]
        if opt.damping == "rayleigh" and n > 1:
            a0[f] = 2 * z * w[0] * w[1] / (w[0] + w[1])
            a1[f] = 2 * z / (w[0] + w[1])
        else:
            a1[f] = 2 * z / w[0]
        g = ct[b] * ag_e[0] + stn[b] * ag_n[0] if d == 0 else -stn[b] * ag_e[0] + ct[b] * ag_n[0]
        Acc[li] = -g
    V = np.zeros(U.size)
    fscale = np.array([model.mass[model.s_off[b]:model.s_off[b + 1]].sum() * G
                       for b in range(nb)])
    hist = np.zeros((nj, 2, nout), np.float32)
    drift_max = np.zeros(nj)
    drift_dir = np.zeros((nj, 2))
    roof_max = np.zeros(nb)
    roof_dir = np.zeros((nb, 2))
    t_peak = np.zeros(nb)
    u_peak = np.zeros((nj, 2))
    counts = np.zeros((nb, 3), np.int64)
    spring_max = np.zeros((ne, 3))
    first_yield = np.full((ne, 3), -1.0)
    tt = st.copy()
    tw = np.zeros((ne, 3), np.bool_)
    yt = y.copy()
    bs = st.copy()
    by = y.copy()
    ktn = np.zeros((ne, 5))
    ktf = np.zeros((ne, 3))
    win = max(1, int(round(opt.window_s / dt)))
    numba.set_parallel_chunksize(1)
    t0 = _time.perf_counter()
    for k0 in range(0, nt, win):
        k1 = min(nt, k0 + win)
        run_members(k0, k1, ag_e, ag_n, float(dt), int(opt.substeps), int(opt.max_level),
                    float(opt.tol), int(opt.max_iter), dec, model.s_off, ct, stn, model.height,
                    pd, model.dof_off, model.el_off, model.n_lines, model.el_kind,
                    model.el_dofs, model.el_geom, model.springs, st, y, U, V, Acc, mass_d, K0,
                    band_off, a0, a1, fscale, tt, tw, yt, bs, by, hist, drift_max, drift_dir,
                    roof_max, roof_dir, t_peak, u_peak, counts, spring_max, first_yield,
                    ktn, ktf)
        if progress is not None:
            progress(k1 * dt, nt * dt, _time.perf_counter() - t0)
    residual = np.zeros((nj, 2))
    for f in range(nf):
        b, d = divmod(f, 2)
        so, n = int(model.s_off[b]), int(model.s_off[b + 1] - model.s_off[b])
        m = int(model.n_lines[f])
        residual[so:so + n, d] = U[int(model.dof_off[f]) + np.arange(n) * (1 + 2 * m) + sway_pos(m)]
    return MemberResponse(np.arange(nout) * dec * dt, hist, drift_max, drift_dir, roof_max,
                          roof_dir, t_peak, u_peak, residual, counts, periods, spring_max,
                          first_yield, gres, _time.perf_counter() - t0)
