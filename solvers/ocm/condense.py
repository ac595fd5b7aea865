"""Condensation of a member-level OCM skeleton to storey springs (done once per building).

This is the reduction that makes a city of buildings cheap to integrate; it is the "equivalent
shear-type model" of Japanese design practice, derived here from the members:

1. **Lumped planar frames.** With a rigid floor diaphragm and a doubly symmetric column grid the
   building does not twist under a uniform ground motion, so each principal direction is one planar
   frame: the parallel frames of that direction are lumped into one (column line ``j`` = all columns
   on grid line ``j``; bay ``j`` = all beams of that bay), stiffnesses and strengths summed. The two
   directions are analysed independently (no biaxial interaction of the column springs).
2. **Initial stiffness** ``K_e,i``: elastic static analysis of the lumped frame (:mod:`frame`:
   members' elastic elements, rigid end springs, column axial springs, beam shear flexibility)
   under the design load pattern (``A_i`` distribution); ``K_e,i = Q_i / delta_i``. This static
   condensation of the joint rotations and vertical displacements under the design pattern is what
   Japanese practice uses to build the storey model of a frame.
3. **Cracking** ``Q_c,i = sum_j lambda_j V_j``: each column line ``j`` of the storey cracks at the
   load factor ``lambda_j = min(M_c / |M|)`` over its two ends (elastic moments of step 2).
4. **Yield strength** ``Q_y,i`` by the nodal moment distribution method (節点振り分け法, the
   Japanese code's method for the storey ultimate strength): at every joint the sum of the beams'
   yield moments is shared among the column ends above and below in proportion to their elastic
   moments; a column end carries the smaller of that share and its own yield moment (base: its
   yield moment). ``Q_y,i = sum_j (M_top + M_bot) / L_f`` (moments at the ends of the flexible
   part, ``L_f`` its length), each line capped at its columns' ``Q_su``.
5. **Yield-secant stiffness** ``K_y,i``: the same static analysis with every member end spring at its
   secant flexibility at yield (``theta_y / M_y``, i.e. every member at Sugano's ``alpha_y``
   times its elastic stiffness); ``K_y,i = Q_i / delta_i``.
6. **Flexural storey spring**: cracking (``Q_c / K_e``, ``Q_c``), yield (``Q_y / K_y``, ``Q_y``),
   post-yield stiffness ``post_yield_ratio * K_e`` (``Q_c <= 0.8 Q_y`` enforced). Its hysteresis is
   the Takeda model too (:mod:`solvers.ocm.takeda`; Takeda et al. calibrated it on RC members
   failing in flexure), with the member springs' unloading exponent.
7. **Shear storey spring** (Takeda), in series: the storey's column shear springs in parallel:
   ``k_s = sum G A / (kappa h)``, cracking ``sum Q_c``, ultimate ``sum Q_su`` at the storey drift
   ``gamma_u h`` (at least twice the elastic drift at ``Q_su``), then ``shear_post_ratio * k_s``.
   The beams' shear springs enter through their flexibility in steps 2 and 5.

The axial springs of the columns enter steps 2 and 5 (overturning deformation). Not represented:
torsion, biaxial interaction, variation of column axial force during shaking, beam shear yielding
(prevented by the design), soil-structure interaction.
"""

from __future__ import annotations

import numpy as np

from solvers.ocm.frame import solve_frame
from solvers.ocm.takeda import takeda_params

COLUMN, BEAM_X, BEAM_Y = 0, 1, 2


def lumped_frame(mem, n, xs, ys, h, direction, springs="rigid", column_shear=False):
    """Planar frame dicts (``col``, ``beam``) for :func:`solve_frame` and per-line strengths.

    ``springs``: ``"rigid"`` (elastic analysis) or ``"secant"`` (members at their yield secant).
    """
    lines = xs if direction == 0 else ys
    m = len(lines)
    line_key = mem["ix"] if direction == 0 else mem["iy"]
    bkind = BEAM_X if direction == 0 else BEAM_Y
    s = mem["level"].astype(int) - 1
    c = mem["kind"] == COLUMN
    b = mem["kind"] == bkind
    EI = mem["E"] * mem["I"]
    out_c = {k: np.zeros((n, m)) for k in ("EI", "EA", "GAs", "Mc", "My", "Qsu", "aEI", "ra", "rb")}
    out_b = {k: np.zeros((n, m - 1)) for k in ("EI", "GAs", "My", "aEI", "ra", "rb")}
    ci, cj = s[c], line_key[c].astype(int)
    Lf = mem["L"] - mem["ra"] - mem["rb"]
    for key, val in (("EI", EI[c]), ("EA", mem["ka"][c] * mem["L"][c]),
                     ("GAs", mem["ks"][c] * Lf[c]), ("Mc", mem["Mc"][c]), ("My", mem["My"][c]),
                     ("Qsu", mem["Qsu"][c]), ("aEI", mem["alpha_y"][c] * EI[c])):
        np.add.at(out_c[key], (ci, cj), val)
    for key in ("ra", "rb"):  # equal within a lumped group
        np.maximum.at(out_c[key], (ci, cj), mem[key][c])
        np.maximum.at(out_b[key], (s[b], line_key[b].astype(int)), mem[key][b])
    bi, bj = s[b], line_key[b].astype(int)
    for key, val in (("EI", EI[b]), ("GAs", mem["ks"][b] * Lf[b]), ("My", mem["My"][b]),
                     ("aEI", mem["alpha_y"][b] * EI[b])):
        np.add.at(out_b[key], (bi, bj), val)
    col = dict(EI=out_c["EI"], EA=out_c["EA"], ra=out_c["ra"], rb=out_c["rb"],
               GAs=out_c["GAs"] if column_shear else np.full((n, m), np.inf))
    beam = dict(EI=out_b["EI"], GAs=out_b["GAs"], ra=out_b["ra"], rb=out_b["rb"])
    out_c["Lf"] = h - out_c["ra"] - out_c["rb"]
    if springs == "secant":
        Lc = out_c["Lf"]
        Lb = np.diff(np.asarray(lines, float))[None, :] - out_b["ra"] - out_b["rb"]
        ac = out_c["aEI"] / out_c["EI"]
        ab = out_b["aEI"] / out_b["EI"]
        col["fa"] = col["fb"] = Lc / (6 * out_c["EI"]) * (1 / ac - 1)
        beam["fa"] = beam["fb"] = Lb / (6 * out_b["EI"]) * (1 / ab - 1)
    return col, beam, out_c, out_b


def nodal_distribution(col_m, col_my, beam_my, col_qsu, lf):
    """Storey yield shears (n,) by the nodal moment distribution method (module docstring, 4).

    ``col_m`` (n, m, 2) elastic column end moments (bottom, top); ``col_my`` (n, m); ``beam_my``
    (n, m-1) yield moments of the lumped beams at each floor; ``col_qsu`` (n, m); ``lf`` (n, m)
    flexible lengths of the columns (the moments are at the ends of the flexible part).
    """
    n, m = col_my.shape
    Mb = np.abs(col_m[..., 0])
    Mt = np.abs(col_m[..., 1])
    top = np.zeros((n, m))
    bot = np.zeros((n, m))
    bot[0] = col_my[0]
    for lev in range(1, n + 1):  # joint at floor `lev`
        sum_b = np.zeros(m)
        sum_b[1:] += beam_my[lev - 1]
        sum_b[:-1] += beam_my[lev - 1]
        below = Mt[lev - 1]
        above = Mb[lev] if lev < n else np.zeros(m)
        tot = below + above
        tot = np.where(tot > 0, tot, 1.0)
        top[lev - 1] = np.minimum(col_my[lev - 1], sum_b * below / tot)
        if lev < n:
            bot[lev] = np.minimum(col_my[lev], sum_b * above / tot)
    v = np.minimum((top + bot) / lf, col_qsu)
    return v.sum(axis=1)


def condense_building(sk, cfg) -> dict:
    """Storey springs of one building (``sk``: a :class:`solvers.ocm.design.Skeleton` or any object
    with ``members``, ``storey``, ``n``, ``xs``, ``ys``, ``bid``; ``cfg``: the design config for the
    spring ratios). Returns a dict for :meth:`StoreyModel.from_buildings` plus diagnostics."""
    n = sk.n
    mem = sk.members
    h = float(sk.storey["h"][0])
    zs = np.arange(n + 1) * h
    Q = np.asarray(sk.storey["Q"], float)
    lat = np.append(Q[:-1] - Q[1:], Q[-1])
    flex = np.zeros((n, 2, 6))
    shear = np.zeros((n, 2, 6))
    diag = {}
    c = mem["kind"] == COLUMN
    cs = mem["level"][c].astype(int) - 1
    ks = np.bincount(cs, mem["ks"][c], n)
    qsc = np.bincount(cs, mem["Qc"][c], n)
    qsu = np.bincount(cs, mem["Qsu"][c], n)
    gam = cfg.unloading_exponent
    for d in range(2):
        lines = sk.xs if d == 0 else sk.ys
        col, beam, cprop, bprop = lumped_frame(mem, n, sk.xs, sk.ys, h, d, "rigid")
        r = solve_frame(lines, zs, col, beam, lat)
        delta = np.diff(np.concatenate([[0.0], r.u[:, 0]]))
        if np.any(delta <= 0):
            raise ValueError(f"building bid={sk.bid}: non-positive storey drift under the design "
                             "load pattern -- the skeleton is inconsistent")
        Ke = Q / delta
        cm = r.col_m[..., 0]
        lam = np.min(cprop["Mc"][..., None] / np.maximum(np.abs(cm), 1e-30), axis=2)
        Qc = (lam * np.abs(r.col_v[..., 0])).sum(axis=1)
        Qy = nodal_distribution(cm, cprop["My"], bprop["My"], cprop["Qsu"], cprop["Lf"])
        col2, beam2, _, _ = lumped_frame(mem, n, sk.xs, sk.ys, h, d, "secant")
        r2 = solve_frame(lines, zs, col2, beam2, lat)
        delta2 = np.diff(np.concatenate([[0.0], r2.u[:, 0]]))
        Ky = Q / delta2
        Qc = np.minimum(Qc, 0.8 * Qy)
        for i in range(n):
            dc, dy = Qc[i] / Ke[i], Qy[i] / Ky[i]
            k1 = (Qy[i] - Qc[i]) / (dy - dc)
            k2 = min(cfg.post_yield_ratio * Ke[i], 0.5 * k1)
            flex[i, d] = takeda_params(dc, Qc[i], dy, Qy[i], k2, gam)
            dsc = qsc[i] / ks[i]
            dsu = max(cfg.shear_ultimate_strain * h, 2.0 * qsu[i] / ks[i])
            k1s = (qsu[i] - qsc[i]) / (dsu - dsc)
            shear[i, d] = takeda_params(dsc, qsc[i], dsu, qsu[i],
                                        min(cfg.shear_post_ratio * ks[i], 0.5 * k1s), gam)
        diag[d] = dict(Ke=Ke, Ky=Ky, Qc=Qc, Qy=Qy, ks=ks, qsc=qsc, qsu=qsu)
    return dict(bid=sk.bid, angle=sk.angle, mass=np.asarray(sk.storey["mass"], float),
                height=np.asarray(sk.storey["h"], float),
                weight_above=np.asarray(sk.storey["weight_above"], float), flex=flex, shear=shear,
                diagnostics=diag)
