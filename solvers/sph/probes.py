"""Pressure and water-height probes sampled during a run (gauges of the SPHERIC test, tide gauges).

Probe file: CSV with a header ``name,quantity,x,y,z`` (m); ``quantity`` is

``pressure``  Shepard interpolation of the fluid pressure at (x, y, z):
              p = sum_b p_b W_b V_b / sum_b W_b V_b over fluid particles within 2h (0 when dry);
``height``    water depth above z at (x, y): the kernel fluid volume fraction phi = sum_b V_b W_b
              integrated along the vertical line from z - 2h up (so a particle just above the floor
              counts whole): exactly the thickness of a horizontally uniform layer, films thinner
              than h included; 0 when dry. Spray above the gauge counts with its volume.
``surface``   the free-surface elevation above z: the highest point of the line where phi reaches
              0.5 (half the kernel support is water), minus z; 0 when dry or thinner than ~h.

The sums are per rank and additive, so a decomposed run adds them before dividing.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import kernels as K


@dataclass
class Probes:
    names: list
    quantity: list
    xyz: np.ndarray

    @classmethod
    def from_csv(cls, path) -> "Probes":
        path = Path(path)
        if not path.exists():
            raise ValueError(f"{path}: probe file does not exist")
        with open(path, newline="") as f:
            rows = list(csv.DictReader(ln for ln in f if not ln.startswith("#")))
        need = {"name", "quantity", "x", "y", "z"}
        if not rows or not need <= set(rows[0]):
            raise ValueError(f"{path}: needs a header with columns {sorted(need)}")
        names, qty, xyz = [], [], []
        for i, r in enumerate(rows, start=2):
            if r["quantity"] not in ("pressure", "height", "surface"):
                raise ValueError(f"{path}: line {i}: quantity {r['quantity']!r} must be pressure, "
                                 "height or surface")
            try:
                xyz.append([float(r["x"]), float(r["y"]), float(r["z"])])
            except ValueError:
                raise ValueError(f"{path}: line {i}: x, y, z must be numbers") from None
            names.append(r["name"])
            qty.append(r["quantity"])
        if len(set(names)) != len(names):
            raise ValueError(f"{path}: probe names must be unique")
        return cls(names, qty, np.asarray(xyz, dtype=np.float64))

    def sample(self, sim) -> dict[str, float]:
        s = sim.state
        out = {}
        pres_i = [i for i, q in enumerate(self.quantity) if q == "pressure"]
        if pres_i:
            pts = self.xyz[pres_i]
            num, den = K.probe_pressure_sums(pts[:, 0].copy(), pts[:, 1].copy(), pts[:, 2].copy(),
                                             s.x, s.y, s.z, s.rho, sim.pressure(), s.mass, s.kind,
                                             s.halo, sim.h, sim.sigma)
            tot = sim.domain.allreduce(np.concatenate([num, den]), "sum")
            num, den = tot[: len(pres_i)], tot[len(pres_i):]
            for k, i in enumerate(pres_i):
                out[self.names[i]] = float(num[k] / den[k]) if den[k] > 0 else 0.0
        h_i = [i for i, q in enumerate(self.quantity) if q in ("height", "surface")]
        if h_i:
            pts = self.xyz[h_i]
            top = float(sim.box_hi[2])
            dz = 0.25 * sim.dx
            zs = np.arange(pts[:, 2].min() - 2.0 * sim.h, top + dz, dz)
            phi = K.probe_column_sums(pts[:, 0].copy(), pts[:, 1].copy(), zs, s.x, s.y, s.z, s.rho,
                                      s.mass, s.kind, s.halo, sim.h, sim.sigma)
            phi = sim.domain.allreduce(phi.ravel(), "sum").reshape(phi.shape)
            for k, i in enumerate(h_i):
                z0 = pts[k, 2]
                if self.quantity[i] == "surface":
                    out[self.names[i]] = surface_height(zs, phi[k], z0)
                else:
                    sel = zs >= z0 - 2.0 * sim.h
                    out[self.names[i]] = float(np.trapezoid(phi[k][sel], zs[sel]))
        return {n: out[n] for n in self.names}


def surface_height(zs: np.ndarray, phi: np.ndarray, z0: float) -> float:
    """Depth above z0 of the highest crossing of phi = 0.5 (linear between samples); 0 if dry."""
    wet = np.flatnonzero((phi >= 0.5) & (zs >= z0))
    if wet.size == 0:
        return 0.0
    k = wet[-1]
    if k + 1 < zs.size:
        f0, f1 = phi[k], phi[k + 1]
        zc = zs[k] + (f0 - 0.5) / (f0 - f1) * (zs[k + 1] - zs[k]) if f0 != f1 else zs[k]
    else:
        zc = zs[k]
    return float(zc - z0)
