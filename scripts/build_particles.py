"""Arrow (vi), CCD GRID -> SPH particles: the city as boundary particles, the input tsunami as fluid.

The study "places particles on the vertices of the structured grid". Here every particle sits on a
3D lattice of spacing ``s`` (``tsunami.particle_spacing``): columns at the grid vertices
``(x0 + i s, y0 + j s)`` and levels ``z_k = k s`` (k integer, so the levels are tied to the vertical
datum and not to any one column).

Sampling the GRID. ``s`` must be an integer multiple or an integer fraction of the grid spacing, so
that the lattice columns are a subset or a refinement of the grid vertices. The ground at a column
is the bilinear interpolation of ``elevation`` (on a coarser lattice this is the vertex value
itself); the building height is that of the grid cell holding the column (the nearest vertex; a
half-way point goes east/north as in the rasteriser) -- interpolating a wall's step would tilt it.

Solid and boundary. Column ``c`` is solid from below up to its top level
``K_c = floor((surface_c + tol) / s)`` (surface = ground + building height, tol = 1e-6 s). The SPH
boundary method is dynamic boundary particles (:mod:`solvers.sph.particle_file`), which needs
``L = ceil(2 h / s)`` layers (3 for h = 1.3 s) so that a fluid particle at a wall sees a full kernel
support of boundary. A solid lattice point becomes a boundary particle when a non-solid point lies
within ``L`` lattice steps of it in every axis (the Chebyshev ball of radius L, which contains the
kernel support 2h <= L s). Per column this is one interval: with ``m_c`` the minimum of ``K`` over
the ``(2L+1)^2`` columns around ``c`` (those of the lattice), the boundary particles of ``c`` are
``m_c - L + 1 <= k <= K_c``. It gives the ground L layers deep, building walls as full columns from
below the ground to the roof along every edge (also where a building meets a lower neighbour), and
roofs L layers deep; the ground under a building's interior, which no fluid can reach, is left out.
Each particle is counted as ``ground`` (at or below the column's ground level), ``wall`` (a building
point with a column within L whose top is below it) or ``roof`` (the other building points), or
``side_wall`` (see below).

Diagonal closure. Two building columns that touch only at a corner (a 2x2 block with solid columns
on one diagonal and lower ones on the other, e.g. a thin wall at 45 degrees) would leave a gap of
sqrt(2) s that a particle can slip through. Before the boundary is built, the higher of the two
other columns is raised to the lower top of the diagonal pair and becomes a building column; this
repeats until no such corner is left (the particle analogue of 4-connectivity).

Fluid. Columns whose centre lies in ``tsunami.input_region`` (the rasteriser's cell-centre rule)
hold fluid particles from ``K_c + 1`` (one spacing above the top boundary particle, so never in a
building or under the ground) up to the water surface ``eta_c`` (``water.level``, or the ground plus
``water.height``). Their mass is ``rho0 s^3`` (each stands for one lattice cell at the reference
density, the convention of DualSPHysics), their density hydrostatic,
``rho = rho0 (1 + rho0 g (eta_c - z) / B)^(1/7)`` with ``B = c0^2 rho0 / 7`` (Tait, gamma = 7), and
their velocity ``tsunami.initial_velocity``. ``c0`` is 10 x the largest speed the water can reach,
``sqrt(|v0|^2 + 2 g F)`` with ``F`` the fall from the highest fluid particle to the lowest particle
(:func:`solvers.sph.params.c0_for`, the bound the solver checks), unless configured. Boundary
particles have ``rho0``, mass ``rho0 s^3``, v = 0.

Trimming (``tsunami.trim``). With rule ``head`` boundary particles above the head level
``z_head = max(eta) + head_factor (D + |v0|^2 / 2g)`` are left out: no water gets there (the
default factor 3 covers the dam-break front, whose stagnation head is 2 D, plus the velocity head).
The same level tops the optional side walls (``tsunami.side_walls``: L columns outside the lattice
along a domain side, solid up to ``z_head``) and, plus the same margin again, the solver's domain
box. Nothing is trimmed horizontally: water may reach any column.
"""

import csv
import logging
import math
from dataclasses import dataclass, field

import numpy as np
import shapely
from numba import njit
from scipy.ndimage import minimum_filter
from shapely.geometry import Polygon, box

from ccd.errors import CCDError
from ccd.grid import GridSpec, read_grid
from ccd.provenance import history_line
from scripts.rasterise_buildings import rasterise_polygons
from solvers.sph.params import c0_for
from solvers.sph.particle_file import BOUNDARY, FLUID, boundary_layers_needed, write_particle_file
from solvers.sph.walls import heightfield_walls

log = logging.getLogger("build_particles")

PARTS = ("ground", "wall", "roof", "side_wall")
GROUND, WALL, ROOF, SIDE = range(4)
SIDES = ("west", "east", "south", "north")
# the horizontal unit vector from each side into the domain
INWARD = {"west": (1.0, 0.0), "east": (-1.0, 0.0), "south": (0.0, 1.0), "north": (0.0, -1.0)}


# --------------------------------------------------------------------------------------------------
# settings
# --------------------------------------------------------------------------------------------------

@dataclass
class Settings:
    """The ``tsunami`` config section, checked (units: m, s, kg)."""

    spacing: float = 1.0
    h_factor: float = 1.3
    rho0: float = 1000.0
    c0: float | None = None
    gravity: float = 9.81
    region: dict = field(default_factory=lambda: {"side": "west", "width": 40.0})
    water_height: float | None = 12.0
    water_level: float | None = None
    velocity: tuple = (5.0, 0.0, 0.0)
    side_walls: tuple = ()
    trim_rule: str = "head"
    head_factor: float = 3.0
    input_mode: str = "block"
    inflow: dict = field(default_factory=dict)

    @classmethod
    def from_config(cls, cfg: dict, source: str = "config (tsunami section)") -> "Settings":
        water = cfg.get("water", {"height": 12.0})
        trim = cfg.get("trim", {})
        mode = cfg.get("input", "block")
        inflow = dict(cfg.get("inflow") or {})
        if mode == "inflow":
            # the block becomes the inflow's buffer strip, filled to the forcing's highest level and
            # moving at its highest speed: that sets the trim level and c0 (the solver replaces the
            # strip's water by the buffer at t = 0)
            inflow.setdefault("side", "north")
            inflow.setdefault("layers", 4)
            inflow.setdefault("forcing", {"type": "steady", "level": 30.0, "velocity": 5.0})
            inflow.setdefault("outflow_sides", [])
            level, speed = inflow_extremes(inflow["forcing"], source)
            spacing = float(cfg.get("particle_spacing", 1.0))
            cfg = dict(cfg, input_region={"side": inflow["side"],
                                          "width": int(inflow["layers"]) * spacing},
                       initial_velocity=[speed * INWARD[inflow["side"]][0],
                                         speed * INWARD[inflow["side"]][1], 0.0])
            water = {"level": level}
        elif mode != "block":
            raise CCDError(source, f"tsunami.input={mode!r}", fix="use 'block' or 'inflow'")
        s = cls(spacing=float(cfg.get("particle_spacing", 1.0)),
                h_factor=float(cfg.get("smoothing_length_factor", 1.3)),
                rho0=float(cfg.get("rho0", 1000.0)), c0=cfg.get("c0"),
                gravity=float(cfg.get("gravity", 9.81)),
                region=dict(cfg.get("input_region", {"side": "west", "width": 40.0})),
                water_height=water.get("height"), water_level=water.get("level"),
                velocity=tuple(float(v) for v in cfg.get("initial_velocity", (5.0, 0.0, 0.0))),
                side_walls=tuple(cfg.get("side_walls", ())),
                trim_rule=trim.get("rule", "head"), head_factor=float(trim.get("head_factor", 3.0)),
                input_mode=mode, inflow=inflow)
        s.check(source)
        return s

    def check(self, source):
        if (self.water_height is None) == (self.water_level is None):
            raise CCDError(source, "tsunami.water needs exactly one of height and level "
                           f"(got height={self.water_height}, level={self.water_level})",
                           fix="e.g. water: {height: 12.0} (m above the ground)")
        given = [k for k in ("box", "polygon", "side") if self.region.get(k) is not None]
        if len(given) != 1:
            raise CCDError(source, f"tsunami.input_region needs exactly one of box, polygon, side "
                           f"(got {given or 'none'})",
                           fix="e.g. input_region: {side: west, width: 40.0}")
        if len(self.velocity) != 3 or not all(map(math.isfinite, self.velocity)):
            raise CCDError(source, f"tsunami.initial_velocity={self.velocity} needs 3 finite values")
        bad = [w for w in self.side_walls if w not in SIDES]
        if bad:
            raise CCDError(source, f"tsunami.side_walls {bad} are not sides", fix=f"use {SIDES}")
        if self.trim_rule not in ("head", "none"):
            raise CCDError(source, f"tsunami.trim.rule={self.trim_rule!r}", fix="use 'head' or 'none'")

    @property
    def h(self) -> float:
        return self.h_factor * self.spacing

    @property
    def layers(self) -> int:
        return boundary_layers_needed(self.h, self.spacing)


# --------------------------------------------------------------------------------------------------
# lattice and sampling
# --------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Lattice:
    """Columns ``(x0 + i s, y0 + j s)``, ``i < nx``, ``j < ny``; ``up``/``down``: grid steps per
    lattice step (coarser) or lattice steps per grid step (finer), one of them 1."""

    x0: float
    y0: float
    s: float
    nx: int
    ny: int
    up: int
    down: int

    @property
    def x(self):
        return self.x0 + self.s * np.arange(self.nx)

    @property
    def y(self):
        return self.y0 + self.s * np.arange(self.ny)


def make_lattice(spec: GridSpec, s: float, source="<grid>") -> Lattice:
    """The particle lattice on grid ``spec``; ``s`` must be commensurate with the grid spacing."""
    q = s / spec.dx
    if q >= 1 - 1e-9:
        r = round(q)
        if abs(q - r) > 1e-6 * q:
            raise CCDError(source, f"tsunami.particle_spacing={s} m is not an integer multiple or "
                           f"fraction of the grid spacing {spec.dx} m",
                           fix=f"use e.g. {spec.dx * max(1, math.floor(q)):g} or {spec.dx * math.ceil(q):g} m")
        return Lattice(spec.x0, spec.y0, spec.dx * r, (spec.nx - 1) // r + 1, (spec.ny - 1) // r + 1, r, 1)
    r = round(1 / q)
    if abs(1 / q - r) > 1e-6 / q:
        raise CCDError(source, f"tsunami.particle_spacing={s} m is not an integer multiple or "
                       f"fraction of the grid spacing {spec.dx} m",
                       fix=f"use e.g. {spec.dx / r:g} m")
    return Lattice(spec.x0, spec.y0, spec.dx / r, (spec.nx - 1) * r + 1, (spec.ny - 1) * r + 1, 1, r)


def _axis_weights(n_lat, lat: Lattice, n_grid):
    """Grid index i0 and weight f of the upper neighbour along one axis, from integers only."""
    k = np.arange(n_lat)
    if lat.down == 1:
        return k * lat.up, np.zeros(n_lat)
    i0 = np.minimum(k // lat.down, n_grid - 2)
    return i0, (k - i0 * lat.down) / lat.down


def sample_grid(lat: Lattice, spec: GridSpec, elevation, building_height, building_id=None):
    """Ground (bilinear) and building height (cell holding the column) at the lattice columns; with
    ``building_id`` also the id of that cell (int32, -1 none) as a third value."""
    i0, fx = _axis_weights(lat.nx, lat, spec.nx)
    j0, fy = _axis_weights(lat.ny, lat, spec.ny)
    i1 = np.minimum(i0 + 1, spec.nx - 1)
    j1 = np.minimum(j0 + 1, spec.ny - 1)
    e = np.asarray(elevation, np.float64)
    fx, fy = fx[None, :], fy[:, None]
    ground = ((1 - fy) * ((1 - fx) * e[np.ix_(j0, i0)] + fx * e[np.ix_(j0, i1)])
              + fy * ((1 - fx) * e[np.ix_(j1, i0)] + fx * e[np.ix_(j1, i1)]))
    if lat.down == 1:
        ii, jj = i0, j0
    else:  # nearest vertex, half-way to the east/north: floor(k / r + 1/2) in integers
        ii = (2 * np.arange(lat.nx) + lat.down) // (2 * lat.down)
        jj = (2 * np.arange(lat.ny) + lat.down) // (2 * lat.down)
    bh = np.asarray(building_height, np.float64)[np.ix_(jj, ii)]
    if building_id is None:
        return ground, bh
    return ground, bh, np.asarray(building_id, np.int32)[np.ix_(jj, ii)]


# --------------------------------------------------------------------------------------------------
# numba kernels
# --------------------------------------------------------------------------------------------------

def close_diagonal_gaps(K, building, ids=None):
    """Raise columns so that no two building columns touch only at a corner (see module doc).

    ``K`` (int64 [ny, nx], top levels), ``building`` (bool) and ``ids`` (int32 building ids, the
    raised column takes the id of the diagonal column whose top it reaches) are modified in place;
    returns the number of raised columns.
    """
    if ids is None:
        ids = np.full(K.shape, -1, np.int32)
    return _close_diagonal_gaps(K, building, ids)


@njit(cache=True)
def _close_diagonal_gaps(K, building, ids):
    ny, nx = K.shape
    raised = 0
    changed = True
    while changed:
        changed = False
        for j in range(ny - 1):
            for i in range(nx - 1):
                for diag in range(2):
                    if diag == 0:   # solid pair (j,i)-(j+1,i+1), others (j,i+1), (j+1,i)
                        ja, ia, jb, ib, jc, ic, jd, id_ = j, i, j + 1, i + 1, j, i + 1, j + 1, i
                    else:           # solid pair (j,i+1)-(j+1,i), others (j,i), (j+1,i+1)
                        ja, ia, jb, ib, jc, ic, jd, id_ = j, i + 1, j + 1, i, j, i, j + 1, i + 1
                    if not (building[ja, ia] and building[jb, ib]):
                        continue
                    w = min(K[ja, ia], K[jb, ib])
                    wid = ids[ja, ia] if K[ja, ia] <= K[jb, ib] else ids[jb, ib]
                    kc, kd = K[jc, ic], K[jd, id_]
                    if max(kc, kd) >= w:
                        continue
                    if kc >= kd:
                        K[jc, ic] = w
                        building[jc, ic] = True
                        ids[jc, ic] = wid
                    else:
                        K[jd, id_] = w
                        building[jd, id_] = True
                        ids[jd, id_] = wid
                    raised += 1
                    changed = True
    return raised


@njit(cache=True)
def _fill_boundary(xs, ys, s, kmin, kmax, G, M, side, offsets, x, y, z, part):
    ny, nx = kmin.shape
    for j in range(ny):
        for i in range(nx):
            o = offsets[j, i]
            for k in range(kmin[j, i], kmax[j, i] + 1):
                x[o] = xs[i]
                y[o] = ys[j]
                z[o] = k * s
                if side[j, i]:
                    part[o] = 3
                elif k <= G[j, i]:
                    part[o] = 0
                elif M[j, i] < k:
                    part[o] = 1
                else:
                    part[o] = 2
                o += 1


@njit(cache=True)
def _fill_fluid(xs, ys, s, k0, k1, eta, offsets, coef, rho0, x, y, z, rho):
    ny, nx = k0.shape
    for j in range(ny):
        for i in range(nx):
            o = offsets[j, i]
            for k in range(k0[j, i], k1[j, i] + 1):
                zk = k * s
                x[o] = xs[i]
                y[o] = ys[j]
                z[o] = zk
                # Tait: rho0 (1 + rho0 g (eta - z) / B)^(1/7) with coef = rho0 g / B = 7 g / c0^2
                rho[o] = rho0 * (1.0 + coef * (eta[j, i] - zk)) ** (1.0 / 7.0)
                o += 1


# --------------------------------------------------------------------------------------------------
# region
# --------------------------------------------------------------------------------------------------

def region_polygon(region: dict, lat: Lattice, source="config (tsunami.input_region)") -> Polygon:
    """The input region as a polygon in the scenario's CRS (a ``side`` strip from the lattice)."""
    xa, ya = lat.x0 - lat.s / 2, lat.y0 - lat.s / 2
    xb, yb = lat.x0 + (lat.nx - 0.5) * lat.s, lat.y0 + (lat.ny - 0.5) * lat.s
    if region.get("box") is not None:
        b = region["box"]
        if not (b["xmax"] > b["xmin"] and b["ymax"] > b["ymin"]):
            raise CCDError(source, f"box {b} is empty", fix="xmax > xmin and ymax > ymin")
        return box(b["xmin"], b["ymin"], b["xmax"], b["ymax"])
    if region.get("polygon") is not None:
        poly = Polygon([tuple(map(float, v)) for v in region["polygon"]])
        if not poly.is_valid or poly.area <= 0:
            raise CCDError(source, f"polygon is not a valid simple polygon ({shapely.is_valid_reason(poly)})",
                           fix="list the vertices in order, without self-intersections")
        return poly
    w = float(region.get("width", 40.0))
    side = region["side"]
    return {"west": box(xa, ya, xa + w, yb), "east": box(xb - w, ya, xb, yb),
            "south": box(xa, ya, xb, ya + w), "north": box(xa, yb - w, xb, yb)}[side]


# --------------------------------------------------------------------------------------------------
# generation
# --------------------------------------------------------------------------------------------------

def generate_particles(spec: GridSpec, elevation, building_height, st: Settings,
                       source="config (tsunami section)", grid_source="<grid>", building_id=None):
    """All particles of the city model and the input block.

    ``elevation`` and ``building_height``: arrays ``[ny, nx]`` on ``spec`` (m); ``building_id``:
    the GRID's ``bid`` layer (int32, -1 none; default: no ids). Returns ``(arrays, attrs, counts,
    info)``: the particle arrays of :mod:`solvers.sph.particle_file` with the wall geometry of
    :mod:`solvers.sph.walls` (see the module docstring), plus ``part`` (0 ground, 1 wall, 2 roof,
    3 side wall, -1 fluid), the file attributes, the counts by kind and part, and diagnostics.
    """
    elevation = np.asarray(elevation)
    if not np.all(np.isfinite(elevation)):
        bad = np.argwhere(~np.isfinite(elevation))[0]
        raise CCDError(grid_source, f"elevation has {int((~np.isfinite(elevation)).sum())} missing "
                       f"values (first at row {bad[0]}, column {bad[1]})",
                       fix="fill the DEM's no-data before building particles")
    lat = make_lattice(spec, st.spacing, source)
    s, L = lat.s, st.layers
    tol = 1e-6 * s
    bid_grid = (np.full(np.shape(elevation), -1, np.int32) if building_id is None
                else np.asarray(building_id, np.int32))
    ground, bh, bid = sample_grid(lat, spec, elevation, building_height, bid_grid)
    surface = ground + bh
    K = np.floor((surface + tol) / s).astype(np.int64)
    G = np.floor((ground + tol) / s).astype(np.int64)
    building = K > G
    n_closed = close_diagonal_gaps(K, building, bid)

    # Input region and water surface.
    poly = region_polygon(st.region, lat, source)
    domain = box(lat.x0 - s / 2, lat.y0 - s / 2, lat.x0 + (lat.nx - 0.5) * s, lat.y0 + (lat.ny - 0.5) * s)
    if not poly.intersects(domain):
        raise CCDError(source, f"tsunami.input_region {tuple(round(v, 2) for v in poly.bounds)} lies "
                       f"outside the domain {tuple(round(v, 2) for v in domain.bounds)}",
                       fix="give the region in the scenario's crs, inside the domain")
    in_region = rasterise_polygons([poly], lat.x, lat.y)[0] == 0
    if not in_region.any():
        raise CCDError(source, "tsunami.input_region holds no particle column (it is thinner than "
                       f"the particle spacing {s} m)", fix="widen the region")
    outside = poly.difference(domain).area / poly.area
    if outside > 1e-9:
        log.warning("%.1f %% of the input region lies outside the domain and is left out", 100 * outside)
    eta = (ground + st.water_height) if st.water_height is not None else np.full_like(ground, st.water_level)
    k0 = K + 1
    k1 = np.floor((eta + tol) / s).astype(np.int64)
    wet = in_region & (k1 >= k0)
    if not wet.any():
        lowest = float(surface[in_region].min())
        raise CCDError(source, f"the water surface is below the ground (or roofs) everywhere in the "
                       f"input region (water level {float(eta[in_region].min()):.2f} m, lowest "
                       f"surface there {lowest:.2f} m)",
                       fix="raise tsunami.water.level, or give water.height above the ground")
    depth = float((eta - surface)[wet].max())
    eta_max = float(eta[wet].max())
    v0 = np.asarray(st.velocity, float)
    speed = float(np.linalg.norm(v0))
    z_head = eta_max + st.head_factor * (depth + speed ** 2 / (2 * st.gravity))
    k_head = int(math.floor(z_head / s + 1e-9))

    # Side walls: L columns outside the lattice, solid up to the head level.
    pad = {w: (L if w in st.side_walls else 0) for w in SIDES}
    pw = ((pad["south"], pad["north"]), (pad["west"], pad["east"]))
    Kp = np.pad(K, pw, constant_values=k_head)
    Gp = np.pad(G, pw, constant_values=k_head)
    side = np.pad(np.zeros(K.shape, bool), pw, constant_values=True)
    xs = lat.x0 + s * np.arange(-pad["west"], lat.nx + pad["east"])
    ys = lat.y0 + s * np.arange(-pad["south"], lat.ny + pad["north"])

    # Boundary: per column the interval m - L + 1 .. K (see module doc), then the head trim.
    M = minimum_filter(Kp, size=2 * L + 1, mode="nearest")
    kmin = M - L + 1
    kmax = np.minimum(Kp, k_head) if st.trim_rule == "head" else Kp
    nb_col = np.maximum(kmax - kmin + 1, 0)
    n_trimmed = int((Kp - kmin + 1).sum() - nb_col.sum())
    nf_col = np.where(wet, k1 - k0 + 1, 0)
    nb, nf = int(nb_col.sum()), int(nf_col.sum())
    if st.c0:
        c0 = float(st.c0)
    else:
        # the solver's bound (solvers.sph.params): |v0|^2 + 2 g x the fall from the highest fluid
        # particle to the lowest particle (particle z = k s), so water running downhill stays
        # below Mach 0.1
        z_low = s * min(int(kmin[nb_col > 0].min()) if nb else np.iinfo(np.int64).max,
                        int(k0[wet].min()))
        c0 = max(10.0 * max(speed, math.sqrt(2 * st.gravity * depth)),
                 c0_for(speed ** 2, s * int(k1[wet].max()) - z_low, st.gravity))
    n = nb + nf

    arrays = {k: np.zeros(n, np.float64) for k in ("x", "y", "z", "vx", "vy", "vz", "rho", "mass")}
    part = np.full(n, -1, np.int8)
    boff = (np.cumsum(nb_col.ravel()) - nb_col.ravel()).reshape(nb_col.shape)
    _fill_boundary(xs, ys, s, kmin, kmax, Gp, M, side, boff, arrays["x"], arrays["y"], arrays["z"], part)
    foff = nb + (np.cumsum(nf_col.ravel()) - nf_col.ravel()).reshape(nf_col.shape)
    _fill_fluid(lat.x, lat.y, s, k0, np.where(wet, k1, k0 - 1), eta, foff, 7.0 * st.gravity / c0 ** 2,
                st.rho0, arrays["x"], arrays["y"], arrays["z"], arrays["rho"])
    arrays["rho"][:nb] = st.rho0
    arrays["mass"][:] = st.rho0 * s ** 3
    for a, v in zip(("vx", "vy", "vz"), v0):
        arrays[a][nb:] = v
    arrays["kind"] = np.concatenate([np.full(nb, BOUNDARY, np.int8), np.full(nf, FLUID, np.int8)])
    arrays["part"] = part
    arrays.update(_wall_geometry(arrays, nb, xs, ys, s, kmax, side,
                                 np.pad(building, pw, constant_values=False),
                                 np.pad(bid, pw, constant_values=-1), ground, pw))

    counts = {("fluid", "all"): nf}
    pc = np.bincount(part[:nb], minlength=4)
    for p, name in enumerate(PARTS):
        counts[("boundary", name)] = int(pc[p])
    counts[("boundary", "all")] = nb
    zmin = float(arrays["z"].min())
    zmax = float(arrays["z"].max())
    attrs = {
        "dx": s, "h": st.h, "rho0": st.rho0, "c0": c0, "dim": 3,
        "boundary_method": "dynamic", "boundary_layers": L,
        "gravity": [0.0, 0.0, -st.gravity],
        "domain_min": [float(xs[0]) - s, float(ys[0]) - s, zmin - s],
        "domain_max": [float(xs[-1]) + s, float(ys[-1]) + s, max(zmax, z_head + (z_head - eta_max))],
        "particle_mass_rule": "rho0 dx^3 (fluid and boundary)",
        "initial_density": "fluid hydrostatic (Tait, gamma 7) below the local water surface; boundary rho0",
        "initial_velocity": list(v0), "water_surface_max": eta_max, "water_depth_max": depth,
        "head_level": z_head, "trim_rule": st.trim_rule, "side_walls": ",".join(st.side_walls) or "none",
        "input_region_wkt": poly.intersection(domain).wkt, "lattice_origin": [lat.x0, lat.y0, 0.0],
        "n_fluid": nf, "n_boundary": nb,
    }
    info = {"lattice": lat, "closed_corners": n_closed, "trimmed": n_trimmed, "wet_columns": int(wet.sum()),
            "region_columns": int(in_region.sum()), "K": K, "G": G, "building": building,
            "in_region": in_region, "eta": eta, "region": poly, "ground": ground}
    return arrays, attrs, counts, info


def _wall_geometry(arrays, nb, xs, ys, s, ktop, side, building, bid, ground, pw) -> dict:
    """The particle-file wall variables (:mod:`solvers.sph.walls`) of the boundary particles: the
    solid is the heightfield of the columns' top voxels (``(ktop + 1/2) s``, trimmed tops at the
    head level); ground particles (at or below their column's ground, outside buildings) mirror
    their ghosts across the DEM's plane (its gradient at the column); ``building_id`` is the
    column's building (walls and roofs), -1 for the ground and the side walls."""
    i = np.rint((arrays["x"][:nb] - xs[0]) / s).astype(np.int64)
    j = np.rint((arrays["y"][:nb] - ys[0]) / s).astype(np.int64)
    part = arrays["part"][:nb]
    gy, gx = np.gradient(ground, s) if min(ground.shape) > 1 else (np.zeros_like(ground),) * 2
    gx = np.pad(gx, pw, mode="edge")
    gy = np.pad(gy, pw, mode="edge")
    on_ground = (part == GROUND) & ~building[j, i] & ~side[j, i]
    wall, area = heightfield_walls((ktop + 0.5) * s, xs[0], ys[0], s, i, j, arrays["z"][:nb], 3,
                                   ground=on_ground, gradient=(gx, gy))
    n = arrays["x"].size
    out = {}
    for k, a in enumerate("xyz"):
        out[f"wall_{a}"] = np.zeros(n)
        out[f"wall_{a}"][:nb] = wall[:, k]
        out[f"area_{a}"] = np.zeros(n)
        out[f"area_{a}"][:nb] = area[:, k]
    ids = np.full(n, -1, np.int32)
    ids[:nb] = np.where(building[j, i] & (part != SIDE) & (part != GROUND), bid[j, i], -1)
    out["building_id"] = ids
    return out


def write_counts(path, counts: dict, case: str):
    """Table 3.1 as CSV: case, kind, part, count."""
    from ccd.atomic import atomic_path

    with atomic_path(path) as tmp:
        with open(tmp, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["case", "kind", "part", "count"])
            for (kind, part), c in counts.items():
                w.writerow([case, kind, part, c])
            w.writerow([case, "all", "all", counts[("fluid", "all")] + counts[("boundary", "all")]])


def inflow_extremes(forcing: dict, source) -> tuple[float, float]:
    """(highest level (m), highest speed into the domain (m/s)) of an inflow forcing."""
    kind = forcing.get("type")
    if kind == "steady":
        try:
            return float(forcing["level"]), max(float(forcing.get("velocity", 0.0)), 0.0)
        except KeyError:
            raise CCDError(source, "tsunami.inflow.forcing of type steady needs level",
                           fix="e.g. forcing: {type: steady, level: 30.0, velocity: 5.0}") from None
    if kind == "timeseries":
        if not forcing.get("file"):
            raise CCDError(source, "tsunami.inflow.forcing of type timeseries needs file",
                           fix="e.g. forcing: {type: timeseries, file: data/merewether/inflow_north.csv}")
        from solvers.sph.boundary_series import read

        try:
            series = read(forcing["file"])
        except ValueError as exc:
            raise CCDError(str(forcing["file"]), str(exc)) from None
        return float(series.eta.max()), max(float(series.u.max()), 0.0)
    raise CCDError(source, f"tsunami.inflow.forcing type {kind!r}", fix="use timeseries or steady")


def open_boundary_spec(st: "Settings", lat, spec_dir) -> dict:
    """The solver's open-boundary specification (:mod:`solvers.sph.open_boundaries`) of
    ``tsunami.input: inflow``: the inflow line ``layers`` lattice rows inside ``inflow.side``, the
    outflow lines as far inside ``inflow.outflow_sides``, over the whole side; the bed is left to the
    solver (the top of the ground particles under each buffer column). Empty lists for ``block``."""
    import os

    if st.input_mode != "inflow":
        return {"inflow": [], "outflow": []}
    s, n_lay = lat.s, int(st.inflow["layers"])
    x_w, x_e = lat.x0 - s / 2, lat.x0 + (lat.nx - 0.5) * s
    y_s, y_n = lat.y0 - s / 2, lat.y0 + (lat.ny - 0.5) * s
    inset = n_lay * s

    def line(side):
        if side == "north":
            return [x_w, y_n - inset], [x_e, y_n - inset]
        if side == "south":
            return [x_w, y_s + inset], [x_e, y_s + inset]
        if side == "west":
            return [x_w + inset, y_s], [x_w + inset, y_n]
        return [x_e - inset, y_s], [x_e - inset, y_n]

    forcing = dict(st.inflow["forcing"])
    if forcing.get("type") == "timeseries":
        forcing["file"] = os.path.relpath(os.path.abspath(forcing["file"]), os.path.abspath(spec_dir))
    side = st.inflow["side"]
    p0, p1 = line(side)
    spec = {"inflow": [{"name": side, "p0": p0, "p1": p1, "normal": list(INWARD[side]),
                        "layers": n_lay, "forcing": forcing}], "outflow": []}
    for o in st.inflow.get("outflow_sides", []):
        if o == side:
            raise CCDError("config (tsunami.inflow)", f"side {side} is both the inflow and an outflow",
                           fix="remove it from outflow_sides")
        q0, q1 = line(o)
        spec["outflow"].append({"name": o, "p0": q0, "p1": q1,
                                "normal": [-INWARD[o][0], -INWARD[o][1]], "layers": n_lay})
    return spec


def build_particles(buildings_grid, elevation_path, particles_path, counts_path, cfg: dict,
                    case="intact", rule="build_particles", source="config (tsunami section)",
                    open_path=None):
    """The rule: read the GRID layers, generate the particles, write the particle file and Table 3.1
    (and, at ``open_path``, the open-boundary specification of ``tsunami.input: inflow``)."""
    st = Settings.from_config(cfg, source)
    ds_e = read_grid(elevation_path, ["elevation"])
    ds_b = read_grid(buildings_grid, ["building_height", "building_id"])
    spec = ds_e.attrs["grid_spec"]
    if ds_b.attrs["grid_spec"] != spec:
        raise CCDError(buildings_grid, f"grid {ds_b.attrs['grid_spec']} differs from the elevation's {spec}",
                       fix="re-run rasterise_buildings on the current elevation.nc")
    log.info("lattice spacing %.3g m on a %.3g m grid of %d x %d vertices, h = %.3g m, %d boundary layers",
             st.spacing, spec.dx, spec.nx, spec.ny, st.h, st.layers)
    arrays, attrs, counts, info = generate_particles(spec, ds_e["elevation"].values,
                                                     ds_b["building_height"].values, st, source,
                                                     str(elevation_path),
                                                     building_id=ds_b["building_id"].values)
    log.info("%s: %d fluid and %d boundary particles (%s); %d corners closed, %d trimmed above %.2f m; "
             "c0 = %.1f m/s, deepest water %.2f m", case, counts[("fluid", "all")], counts[("boundary", "all")],
             ", ".join(f"{p} {counts[('boundary', p)]}" for p in PARTS), info["closed_corners"],
             info["trimmed"], attrs["head_level"], attrs["c0"], attrs["water_depth_max"])
    hist = [ds_b.attrs.get("history", ""),
            history_line(rule, [str(buildings_grid), str(elevation_path)], cfg)]
    attrs.update({"case": case, "history": "\n".join(h for h in hist if h),
                  "crs_wkt": ds_e.attrs["crs"].to_wkt()})
    write_particle_file(particles_path, arrays, attrs)
    write_counts(counts_path, counts, case)
    if open_path is not None:
        import json
        from pathlib import Path

        from solvers._files import atomic_write_bytes

        spec = open_boundary_spec(st, info["lattice"], Path(open_path).parent)
        if spec["inflow"]:
            log.info("%s: inflow along the %s side (%d layers) driven by %s; outflow: %s", case,
                     st.inflow["side"], st.inflow["layers"], st.inflow["forcing"],
                     ", ".join(st.inflow["outflow_sides"]) or "none")
        atomic_write_bytes(open_path, json.dumps(spec, indent=1).encode())
    return counts, attrs


if __name__ == "__main__" and "snakemake" in globals():
    from scripts._common import setup_logging, snakemake_log

    smk = snakemake  # noqa: F821 -- injected by Snakemake
    setup_logging(snakemake_log(smk))
    build_particles(smk.input.buildings, smk.input.elevation, smk.output.particles, smk.output.counts,
                    dict(smk.params.tsunami), case=smk.wildcards.case, rule=smk.rule,
                    open_path=smk.output.open_boundaries)
