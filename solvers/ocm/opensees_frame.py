"""The same member-level planar frame in OpenSeesPy: an independent cross-check of
:mod:`solvers.ocm.members` (used by tests/test_ocm_opensees.py and benchmarks/bench_ocm.py).

One frame (building ``b``, axis ``d``) of a :class:`solvers.ocm.members.MemberModel` becomes, per
member: rigid joint zones (elastic elements 1e6 times stiffer than the member), a rotational
``zeroLength`` spring at each end of the flexible part (``Hysteretic`` on the member's trilinear
backbone; its translations tied by springs 1e6 times stiffer than the member), the elastic element in two ``elasticBeamColumn`` halves (same ``EI``; the column's
axial stiffness ``EA / L``), and between the halves a transverse ``zeroLength`` shear spring
(``Hysteretic`` on the shear spring's backbone). Floors: a rigid diaphragm (``equalDOF`` on the
horizontal displacement of every joint of the floor), the floor mass on its first joint. Gravity:
the beams' uniform load on the elastic halves and the rigid zones' load at the joints, applied
statically and held. Damping ``rayleigh(a0, 0, a1, 0)`` on the initial stiffness (zero-length
springs included with ``-doRayleigh``). Newmark average acceleration, Newton.

What cannot be made equal: ``Hysteretic`` unloads with ``k_0 (d_m / d_1)^-beta`` from its first
backbone point and always reloads toward the side's peak, Takeda with its own unloading stiffness
and inner-loop rule (:mod:`solvers.ocm.takeda`); elastic response is the same model.

Requires ``openseespy`` (a test extra) and the system BLAS/LAPACK it links.
"""

from __future__ import annotations

import numpy as np

from solvers.ocm.members import COLUMN

PENALTY = 1.0e6  # stiffness of the rigid zones and ties / the member's own


def _hysteretic(ops, tag, p, beta=0.4):
    dc, fc, dy, fy, k2 = p[0], p[1], p[2], p[3], p[4]
    d3 = 100.0 * dy
    f3 = fy + k2 * (d3 - dy)
    ops.uniaxialMaterial("Hysteretic", tag, fc, dc, fy, dy, f3, d3, -fc, -dc, -fy, -dy, -f3, -d3,
                         1.0, 1.0, 0.0, 0.0, beta)


class OpenSeesFrame:
    """Build frame ``f = 2 b + d`` of ``model`` in a fresh OpenSees domain."""

    def __init__(self, ops, model, f, xs, beta=0.4):
        self.ops = ops
        b, d = divmod(f, 2)
        so, n = int(model.s_off[b]), int(model.s_off[b + 1] - model.s_off[b])
        m = int(model.n_lines[f])
        h = model.height[so:so + n]
        zs = np.concatenate([[0.0], np.cumsum(h)])
        xs = np.asarray(xs, float)
        ops.wipe()
        ops.model("basic", "-ndm", 2, "-ndf", 3)
        self.joint = {}
        tag = 0

        def node(x, z):
            nonlocal tag
            tag += 1
            ops.node(tag, float(x), float(z))
            return tag

        for lev in range(n + 1):
            for j in range(m):
                self.joint[lev, j] = node(xs[j], zs[lev])
                if lev == 0:
                    ops.fix(self.joint[lev, j], 1, 1, 1)
        self.floor = [self.joint[lev, 0] for lev in range(1, n + 1)]
        for lev in range(1, n + 1):
            for j in range(1, m):
                ops.equalDOF(self.joint[lev, 0], self.joint[lev, j], 1)
            ops.mass(self.joint[lev, 0], float(model.mass[so + lev - 1]), 0.0, 0.0)
        ops.geomTransf("Linear", 1)
        self.springs = []  # (element tag, member index, spring index 0/1/2)
        etag = 0
        mtag = 0
        self.halves = []
        self.zone_loads = []
        for e in range(int(model.el_off[f]), int(model.el_off[f + 1])):
            Lf, ra, rb, EI, EAL, q = model.el_geom[e]
            lev, line = int(model.el_level[e]), int(model.el_line[e])
            if model.el_kind[e] == COLUMN:
                a, bj = self.joint[lev - 1, line], self.joint[lev, line]
                s = np.array([0.0, 1.0])
                trans, axial = 1, 2
            else:
                a, bj = self.joint[lev, line], self.joint[lev, line + 1]
                s = np.array([1.0, 0.0])
                trans, axial = 2, 1
            pa = np.array(ops.nodeCoord(a))
            pb = np.array(ops.nodeCoord(bj))
            ends = []
            for jn, p0, off in ((a, pa, ra), (bj, pb, -rb)):
                if abs(off) > 0.0:  # the rigid joint zone: an element 1e6 times stiffer
                    fe = node(*(p0 + off * s))
                    etag += 1
                    ops.element("elasticBeamColumn", etag, jn, fe, 1.0, PENALTY * EI, 1.0, 1)
                else:
                    fe = jn
                ends.append((fe, node(*(p0 + off * s))))
            mid_a = node(*(pa + (ra + 0.5 * Lf) * s))
            mid_b = node(*(pa + (ra + 0.5 * Lf) * s))
            k_tie = PENALTY * (EAL + 12.0 * EI / Lf ** 3 + 1.0)
            ops.uniaxialMaterial("Elastic", 10 ** 6 + e, k_tie)
            ops.uniaxialMaterial("Elastic", 2 * 10 ** 6 + e, PENALTY * EI)
            tie, rot_tie = 10 ** 6 + e, 2 * 10 ** 6 + e
            # end springs (rotation; translations tied) and the shear spring (transverse)
            for k, (outer, inner) in enumerate(ends):
                p = model.springs[e, k]
                mat = rot_tie
                if p[0] > 0.0:
                    mtag += 1
                    _hysteretic(ops, mtag, p, beta)
                    mat = mtag
                etag += 1
                ops.element("zeroLength", etag, outer, inner, "-mat", tie, tie, mat,
                            "-dir", 1, 2, 3, "-doRayleigh", 1)
                if p[0] > 0.0:
                    self.springs.append((etag, e, k))
            ps = model.springs[e, 2]
            mat = tie
            if ps[0] > 0.0:
                mtag += 1
                _hysteretic(ops, mtag, ps, beta)
                mat = mtag
            mats = [tie, tie, rot_tie]
            mats[trans - 1] = mat
            etag += 1
            ops.element("zeroLength", etag, mid_a, mid_b, "-mat", *mats, "-dir", 1, 2, 3,
                        "-doRayleigh", 1)
            if ps[0] > 0.0:
                self.springs.append((etag, e, 2))
            # elastic halves: E = EI (I = 1); the area gives the column's axial stiffness EA / L
            area = EAL * Lf / EI if EAL > 0.0 else 1.0e3 * 12.0 / Lf ** 2
            for i_, j_ in ((ends[0][1], mid_a), (mid_b, ends[1][1])):
                etag += 1
                ops.element("elasticBeamColumn", etag, i_, j_, area, EI, 1.0, 1)
                if q != 0.0:
                    self.halves.append((etag, q))
            if q != 0.0:
                # the rigid zones' own load, at the joints (force and its moment about the joint)
                self.zone_loads.append((a, -q * ra, -q * ra * ra / 2.0))
                self.zone_loads.append((bj, -q * rb, q * rb * rb / 2.0))
        self.n, self.m = n, m

    def gravity(self, steps=20):
        ops = self.ops
        ops.timeSeries("Linear", 1)
        ops.pattern("Plain", 1, 1)
        for etag, q in self.halves:
            ops.eleLoad("-ele", etag, "-type", "-beamUniform", -q)
        for jn, fz, mz in self.zone_loads:
            ops.load(jn, 0.0, fz, mz)
        ops.constraints("Transformation")
        ops.numberer("RCM")
        # BandGeneral here (20 static steps, cheap): after a gravity analysis with UmfPack,
        # OpenSees' eigen periods of the near-bilinear 5-storey frame moved by 1.4 % (not the
        # transient: same peaks), so the periods are taken as they always were
        ops.system("BandGeneral")
        ops.test("NormDispIncr", 1e-9, 100)
        ops.algorithm("NewtonLineSearch")
        ops.integrator("LoadControl", 1.0 / steps)
        ops.analysis("Static")
        if ops.analyze(steps) != 0:
            raise RuntimeError("OpenSees gravity analysis failed")
        ops.loadConst("-time", 0.0)
        ops.wipeAnalysis()

    def periods(self, k=3):
        lam = self.ops.eigen("-fullGenLapack", min(k, self.n))
        return 2 * np.pi / np.sqrt(np.asarray(lam))

    def transient(self, ag, dt, nsub, a0, a1):
        """Floor displacements (n, steps+1) at record steps, and the peak |u| per floor over
        every solver step; ``ag`` along the frame (m/s^2)."""
        ops = self.ops
        ops.rayleigh(a0, 0.0, a1, 0.0)
        ops.timeSeries("Path", 2, "-dt", dt, "-values", *np.asarray(ag, float).tolist())
        ops.pattern("UniformExcitation", 2, 1, "-accel", 2)
        ops.constraints("Transformation")
        ops.numberer("RCM")
        # sparse LU: with BandGeneral (and the floors' equalDOF under the Transformation handler)
        # the 3-bay 5-storey transient took 48.2 s, with UmfPack 1.8 s, the roof peak equal to
        # 5e-10 of it: compare the member model with OpenSees at its best
        ops.system("UmfPack")
        ops.test("NormDispIncr", 1e-9, 50)
        ops.algorithm("Newton")
        ops.integrator("Newmark", 0.5, 0.25)
        ops.analysis("Transient")
        out = np.zeros((self.n, len(ag)))
        peak = np.zeros(self.n)
        for k in range(1, len(ag)):
            for _ in range(nsub):
                if ops.analyze(1, dt / nsub) != 0:
                    raise RuntimeError(f"OpenSees step {k} failed")
                u = np.array([ops.nodeDisp(t, 1) for t in self.floor])
                peak = np.maximum(peak, np.abs(u))
            out[:, k] = u
        return out, peak
