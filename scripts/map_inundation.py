"""Results back into CCD: maximum depth, maximum speed and arrival time of the SPH flow on the CCD grid.

Inputs of one case: the SPH output folder (``OUT/frames/frame_NNNNNN.nc``, :mod:`solvers.sph.output`),
the particle file the run started from (its ``mass`` per particle id; the frames carry no mass), the
CCD ``elevation`` grid and the case's rasterised buildings (``surface`` = ground + building height)
on the same grid, and the case's building SHAPE layer. Outputs: one GRID file with the layers
``max_depth`` (m), ``max_speed`` (m s-1), ``arrival_time`` (s) and ``max_momentum_flux``
(m3 s-2) of :data:`ccd.layers.GRID_LAYERS`, and a CSV table of the flow around each building.

Method (a contract: the gauges, the difference layer and the figures rely on it)
-------------------------------------------------------------------------------
1. **Columns.** Fluid particles are binned into square columns of side ``b`` (``bin_size``; default
   ``max(2 x particle spacing, grid spacing)``; ``b`` smaller than the particle spacing is refused
   because columns would alternate between full and empty). Column edges lie at ``x0 - g/2 + i b``
   and ``y0 - g/2 + j b`` (``x0, y0``: the grid's first vertex, ``g``: grid spacing), so that when
   ``b`` is a multiple of ``g`` every column holds exactly ``(b/g)^2`` grid vertices, no vertex lies
   on a column edge, and the particle lattice of the city model (columns at grid vertices) sits
   inside the columns, not on their edges. Particles outside the grid's cell extent are ignored
   (counted in the log). In a 2D run (``dim = 2``, the x-z plane) the columns are strips along x over
   the whole grid and the result is the same on every grid row.
   Why 2 spacings: the depth of a column is quantised to one particle, ``s^3 / b^2`` (``s`` for
   ``b = s``, ``s/4`` for ``b = 2s``), and once the lattice disorders a column of one spacing holds
   one or two particles more or fewer than the water above it: in the 2D dam break of
   tests/test_inundation_dambreak.py (20 layers) ``b = s`` gives a maximum depth 10 % too high at the
   back wall, ``b = 2s`` 0.5 %. Two spacings are still within the kernel support ``2h = 2.6 s``, the
   resolution of the SPH solution itself.
2. **Attached water (spray filter).** A column's base is the highest ``surface`` (ground plus building
   height of the case) over the grid vertices in the column (a column without a vertex takes the vertex
   nearest to its centre). Its particles are sorted by height; the lowest one counts only when it is at
   most ``gap`` above the base, and each next one only when it is at most ``gap`` above the previous
   counted one. Particles above the first larger gap (spray, splashes, droplets over dry ground) are
   left out. ``gap`` (``contiguity_gap``) defaults to the kernel support ``2 h`` of the run: particles
   farther apart than that do not interact, so a stack above such a gap is detached water.
3. **Depth and speed of a column.** Depth is volume based: ``d = sum(m_k / rho_k) / A`` over the
   attached particles, ``A = b^2`` (``b`` per unit width in 2D; ``m`` is then mass per unit width).
   With ``n`` lattice layers of spacing ``s`` this is ``n s rho0 / rho``, i.e. the water column height
   to within the fluid's compression (~1 % at c0 = 10 max speed). Speed is the depth-averaged
   horizontal speed ``|sum m_k (vx_k, vy_k)| / sum m_k`` of the attached particles (0 in a dry column).
4. **Onto the grid.** A grid vertex takes the values of the column that contains it (nearest-column,
   piecewise constant: it keeps the maxima and is exact within one bin). Because this mapping commutes
   with the maximum over frames, all accumulation happens on columns and is mapped once at the end.
5. **Over time** (frames in file order, times strictly increasing):
   ``max_depth`` is the maximum of ``d`` over the frames (0 where no water ever came);
   a cell is **wet** when ``d > wet_threshold``; ``max_speed`` is the maximum speed over the frames in
   which the cell is wet (0 where it never is: speeds of films thinner than the threshold are noise);
   ``arrival_time`` is the first time the cell is wet: with ``arrival_interpolation = "linear"`` the
   time where ``d`` crosses the threshold between the last dry frame and the first wet one (linear in
   time), with ``"frame"`` the time of the first wet frame. A cell wet in the first frame arrives at
   that frame's time (the initial water). **Where the cell is never wet, arrival_time is NaN** (the
   netCDF ``_FillValue``). ``max_momentum_flux`` is the maximum over the wet frames of ``d u^2``
   (``u`` the column's speed): the quantity the hydrodynamic force on a structure per unit width
   scales with (FEMA P-646, 2019: F = rho C_d B (h u^2)_max / 2), which peaks neither where the
   water is deepest nor where it is fastest. Values are sampled at the frame times only: a peak
   between two frames is not seen, so choose the frame interval accordingly.

Buildings. For each building (``bid``; the parts of a multi-part building together) the ring of width
``w`` (``building_ring_width``) around its footprint is ``buffer(w) - footprint``; the statistics are
over the grid vertices in the ring that are not covered by any building of the case (``building_id``
of the rasterised layer = -1): ``max_depth_m``, ``max_speed_m_s`` and ``max_momentum_flux_m3_s2``
(maxima), ``arrival_time_s``
(the earliest arrival; empty where the ring is never wet) and ``n_cells`` (0: no free vertex in the
ring; the values are then empty), with the building's ``height_m`` and, in a layer that has it (the
damaged case), ``collapsed`` (0/1) copied from the SHAPE layer.

Frames are read one at a time (memory of one frame plus the column arrays).
"""

import csv
import logging
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import shapely

from ccd.atomic import atomic_path
from ccd.errors import CCDError
from ccd.grid import GridSpec, read_grid, write_grid
from ccd.provenance import history_line
from ccd.shape import read_buildings

log = logging.getLogger("map_inundation")

FRAME_VARIABLES = ("x", "y", "z", "vx", "vy", "vz", "rho")
ARRIVAL_MODES = ("linear", "frame")
BUILDING_COLUMNS = ("bid", "n_cells", "max_depth_m", "max_speed_m_s", "arrival_time_s", "height_m",
                    "max_momentum_flux_m3_s2")
METHOD_TEXT = ("volume depth sum(m/rho)/b^2 of particles contiguous from the column base (gaps <= "
               "contiguity_gap); mass-weighted horizontal speed; grid vertex = containing column; "
               "max over frames; arrival = first time depth > wet_threshold")


@dataclass(frozen=True)
class Settings:
    """Settings of the method (module docstring); ``None`` means the documented default."""

    wet_threshold: float = 0.1                  # m
    bin_size: float | None = None               # m; None: max(2 particle spacings, grid spacing)
    contiguity_gap: float | None = None         # m; None: 2 h of the run
    arrival_interpolation: str = "linear"       # "linear" | "frame"

    @classmethod
    def from_params(cls, params: dict, source="config products") -> "Settings":
        keys = {f: params[f] for f in cls.__dataclass_fields__ if f in params}
        s = cls(**keys)
        s.validate(source)
        return s

    def validate(self, source="config products"):
        if not (self.wet_threshold > 0):
            raise CCDError(source, f"wet_threshold={self.wet_threshold} must be positive (m)")
        if self.bin_size is not None and not self.bin_size > 0:
            raise CCDError(source, f"bin_size={self.bin_size} must be positive (m) or null")
        if self.contiguity_gap is not None and not self.contiguity_gap > 0:
            raise CCDError(source, f"contiguity_gap={self.contiguity_gap} must be positive (m) or null")
        if self.arrival_interpolation not in ARRIVAL_MODES:
            raise CCDError(source, f"arrival_interpolation={self.arrival_interpolation!r} is not one "
                           f"of {ARRIVAL_MODES}")


# --------------------------------------------------------------------------------------------------
# frames
# --------------------------------------------------------------------------------------------------

def list_frames(sph_dir) -> list[Path]:
    """The frame files of an SPH output folder (or of its ``frames`` folder itself) in order;
    CCDError when there are none. The one reader of the solver's frames for the workflow's scripts
    (map_inundation, extract_gauges, plot_flow, animate_flow): :func:`list_frames`,
    :func:`frame_times`, :func:`read_frame`, :func:`iter_frames`."""
    sph_dir = Path(sph_dir)
    frames_dir = sph_dir / "frames"
    if not frames_dir.is_dir() and sph_dir.name == "frames" and sph_dir.is_dir():
        frames_dir = sph_dir
    if not frames_dir.is_dir():
        raise CCDError(frames_dir, "the SPH frames folder does not exist",
                       fix="run the SPH solver with --out pointing at " + str(sph_dir))
    files = sorted(frames_dir.glob("frame_*.nc"))
    if not files:
        raise CCDError(frames_dir, "no frame_*.nc files in the SPH frames folder",
                       fix="run the SPH solver with a --frame-interval")
    return files


@dataclass
class Frame:
    """The fluid particles of one frame (float64 arrays along ``particle``)."""

    path: Path
    time: float
    pid: np.ndarray
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    vz: np.ndarray
    rho: np.ndarray
    dim: int
    dx: float
    h: float
    rho0: float
    mass: np.ndarray | None = None  # frames of this version carry it (inflow particles need it)


def read_frame(path) -> Frame:
    """Read and validate one frame file (``solvers/sph/output.py`` format)."""
    import netCDF4

    path = Path(path)
    try:
        ds = netCDF4.Dataset(path, "r")
    except Exception as exc:
        raise CCDError(path, f"cannot open the frame as netCDF ({exc})",
                       fix="the file is truncated; rerun the SPH solver") from exc
    try:
        ds.set_auto_mask(False)
        missing = [v for v in FRAME_VARIABLES + ("particle", "time") if v not in ds.variables]
        if missing:
            raise CCDError(path, f"frame variables {missing} are missing",
                           fix="frames must be written by solvers.sph (x y z vx vy vz rho p, time)")
        attrs = {k: ds.getncattr(k) for k in ds.ncattrs()}
        for k in ("dim", "dx", "h"):
            if k not in attrs:
                raise CCDError(path, f"global attribute {k!r} is missing", fix="rerun the SPH solver")
        arr = {v: np.asarray(ds.variables[v][:], dtype=np.float64) for v in FRAME_VARIABLES}
        mass = (np.asarray(ds.variables["mass"][:], dtype=np.float64) if "mass" in ds.variables
                else None)
        pid = np.asarray(ds.variables["particle"][:], dtype=np.int64)
        time = float(np.asarray(ds.variables["time"][:]).reshape(-1)[0])
    finally:
        ds.close()
    n = pid.size
    for v, a in arr.items():
        if a.shape != (n,):
            raise CCDError(path, f"variable {v!r} has shape {a.shape}, expected ({n},)")
    if not math.isfinite(time):
        raise CCDError(path, "frame time is not finite")
    dim = int(attrs["dim"])
    if dim not in (2, 3):
        raise CCDError(path, f"attribute dim={dim} must be 2 or 3")
    return Frame(path, time, pid, arr["x"], arr["y"], arr["z"], arr["vx"], arr["vy"], arr["vz"],
                 arr["rho"],
                 dim, float(attrs["dx"]), float(attrs["h"]), float(attrs.get("rho0", 1000.0)),
                 mass=mass)


def frame_time(path) -> float:
    """The time (s) of one frame file, without reading its particles."""
    import netCDF4

    try:
        with netCDF4.Dataset(path, "r") as ds:
            return float(np.asarray(ds.variables["time"][:]).reshape(-1)[0])
    except Exception as exc:
        raise CCDError(path, f"cannot read the frame's time ({type(exc).__name__}: {exc})",
                       fix="the file is truncated; rerun the SPH solver") from exc


def _check_after(path, t: float, last: float) -> None:
    if not t > last:
        raise CCDError(path, f"frame time {t} s does not come after the previous one ({last} s)",
                       fix="remove stale frames (e.g. from an older run) from the folder")


def frame_times(sph_dir) -> list[tuple[float, Path]]:
    """(time in s, path) of every frame in order, checking that times increase strictly."""
    out = []
    for f in list_frames(sph_dir):
        t = frame_time(f)
        _check_after(f, t, out[-1][0] if out else -math.inf)
        out.append((t, f))
    return out


def iter_frames(sph_dir):
    """Yield the frames one by one, checking that times increase strictly."""
    last = -math.inf
    for f in list_frames(sph_dir):
        fr = read_frame(f)
        _check_after(f, fr.time, last)
        last = fr.time
        yield fr


def read_masses(particles_path) -> np.ndarray:
    """Masses of the particle file by particle id (kg, or kg/m in 2D); boundary particles are NaN."""
    import netCDF4

    p = Path(particles_path)
    if not p.exists():
        raise CCDError(p, "particle file does not exist", fix="run the rule that builds the particles")
    try:
        with netCDF4.Dataset(p, "r") as ds:
            ds.set_auto_mask(False)
            mass = np.asarray(ds.variables["mass"][:], dtype=np.float64)
            kind = np.asarray(ds.variables["kind"][:])
    except KeyError as exc:
        raise CCDError(p, f"variable {exc} is missing from the particle file",
                       fix="write it with solvers.sph.particle_file.write_particle_file") from exc
    except OSError as exc:
        raise CCDError(p, f"cannot open the particle file ({exc})") from exc
    mass = mass.copy()
    mass[kind != 0] = np.nan
    return mass


def frame_masses(frame: Frame, masses: np.ndarray | None) -> np.ndarray:
    """Mass of each particle of ``frame``: the frame's own (frames carry it; an inflow creates
    particles the particle file does not have), else the particle file's by id, else ``rho0 dx^dim``
    (the lattice mass)."""
    if frame.mass is not None:
        if frame.mass.shape != frame.pid.shape or not np.all(np.isfinite(frame.mass)):
            raise CCDError(frame.path, "variable 'mass' is not one finite value per particle",
                           fix="rerun the SPH solver")
        return frame.mass
    if masses is None:
        return np.full(frame.pid.size, frame.rho0 * frame.dx ** frame.dim)
    if frame.pid.size and (frame.pid.min() < 0 or frame.pid.max() >= masses.size):
        raise CCDError(frame.path, f"particle ids up to {frame.pid.max()} but the particle file has "
                       f"{masses.size} particles", fix="frames and particle file are of different runs")
    m = masses[frame.pid]
    bad = ~np.isfinite(m)
    if bad.any():
        raise CCDError(frame.path, f"particle {frame.pid[bad][0]} is not a fluid particle of the "
                       "particle file", fix="frames and particle file are of different runs")
    return m


# --------------------------------------------------------------------------------------------------
# columns
# --------------------------------------------------------------------------------------------------

@dataclass
class Columns:
    """Square columns of side ``b`` over a CCD grid (module docstring, step 1).

    ``base_values`` (m) and ``info`` (settings resolved from the first frame) are filled by
    :func:`column_series`.
    """

    spec: GridSpec
    b: float
    dim: int = 3
    base_values: np.ndarray | None = None
    info: dict = field(default_factory=dict)

    @property
    def xe(self) -> float:
        return self.spec.x0 - 0.5 * self.spec.dx

    @property
    def ye(self) -> float:
        return self.spec.y0 - 0.5 * self.spec.dx

    @property
    def ncx(self) -> int:
        return int(math.ceil(self.spec.nx * self.spec.dx / self.b - 1e-9))

    @property
    def ncy(self) -> int:
        return 1 if self.dim == 2 else int(math.ceil(self.spec.ny * self.spec.dx / self.b - 1e-9))

    @property
    def size(self) -> int:
        return self.ncx * self.ncy

    @property
    def area(self) -> float:
        """Plan area of a column (m^2; m per unit width in 2D)."""
        return self.b * self.b if self.dim == 3 else self.b

    def index(self, x, y) -> np.ndarray:
        """Flat column index of points (x, y); -1 outside the grid's cell extent."""
        ix = np.floor((np.asarray(x, float) - self.xe) / self.b)
        ok = np.isfinite(ix) & (ix >= 0) & (ix < self.ncx)
        if self.dim == 3:
            iy = np.floor((np.asarray(y, float) - self.ye) / self.b)
            ok &= np.isfinite(iy) & (iy >= 0) & (iy < self.ncy)
            ok &= (np.asarray(x) < self.xe + self.spec.nx * self.spec.dx) & \
                  (np.asarray(y) < self.ye + self.spec.ny * self.spec.dx)
            flat = np.where(ok, iy * self.ncx + ix, -1)
        else:
            ok &= np.asarray(x) < self.xe + self.spec.nx * self.spec.dx
            flat = np.where(ok, ix, -1)
        return flat.astype(np.int64)

    def vertex_columns(self) -> np.ndarray:
        """Column index of every grid vertex, shape (ny, nx)."""
        X, Y = np.meshgrid(self.spec.x, self.spec.y)
        return self.index(X, Y)

    def to_grid(self, values: np.ndarray) -> np.ndarray:
        """Column values onto the grid vertices (the containing column), shape (ny, nx)."""
        return np.asarray(values)[self.vertex_columns()]

    def base(self, surface: np.ndarray) -> np.ndarray:
        """Highest surface over the vertices of each column (nearest vertex where a column has none)."""
        vc = self.vertex_columns().ravel()
        base = np.full(self.size, -np.inf)
        np.maximum.at(base, vc, np.asarray(surface, float).ravel())
        empty = np.flatnonzero(~np.isfinite(base))
        if empty.size:
            cx = self.xe + (empty % self.ncx + 0.5) * self.b
            cy = self.ye + (empty // self.ncx + 0.5) * self.b if self.dim == 3 else \
                np.full(empty.size, self.spec.y0)
            i = np.clip(np.rint((cx - self.spec.x0) / self.spec.dx), 0, self.spec.nx - 1).astype(int)
            j = np.clip(np.rint((cy - self.spec.y0) / self.spec.dx), 0, self.spec.ny - 1).astype(int)
            base[empty] = np.asarray(surface, float)[j, i]
        return base


def column_fields(x, y, z, vx, vy, rho, mass, cols: Columns, base: np.ndarray, gap: float):
    """Depth (m) and depth-averaged horizontal speed (m s-1) of every column, and particle counts.

    Returns ``depth, speed, n_attached, n_detached, n_outside`` (module docstring, steps 2-3).
    """
    col = cols.index(x, y)
    ok = (col >= 0) & np.isfinite(z) & np.isfinite(rho) & (rho > 0)
    n_outside = int(np.count_nonzero(col < 0))
    col, z, vx, vy, rho, mass = col[ok], z[ok], vx[ok], vy[ok], rho[ok], mass[ok]
    zeta = z - base[col]                       # height above the column's base
    order = np.lexsort((zeta, col))            # by column, then by height
    cs, zs = col[order], zeta[order]
    n = cs.size
    if n == 0:
        zero = np.zeros(cols.size)
        return zero, zero.copy(), 0, 0, n_outside
    start = np.empty(n, bool)
    start[0] = True
    start[1:] = cs[1:] != cs[:-1]
    step = np.empty(n)
    step[0] = 0.0
    step[1:] = zs[1:] - zs[:-1]
    broken = np.where(start, zs > gap, step > gap)
    # a particle is attached when no break occurred at or below it within its column
    cum = np.cumsum(broken)
    seg = np.cumsum(start) - 1
    first = np.flatnonzero(start)
    before = (cum - broken)[first][seg]
    att = order[cum - before == 0]
    c = col[att]
    m = mass[att]
    vol = np.bincount(c, m / rho[att], minlength=cols.size)
    msum = np.bincount(c, m, minlength=cols.size)
    px = np.bincount(c, m * vx[att], minlength=cols.size)
    py = np.bincount(c, m * vy[att], minlength=cols.size)
    depth = vol / cols.area
    speed = np.divide(np.hypot(px, py), msum, out=np.zeros(cols.size), where=msum > 0)
    return depth, speed, int(att.size), int(n - att.size), n_outside


# --------------------------------------------------------------------------------------------------
# accumulation over frames
# --------------------------------------------------------------------------------------------------

class Accumulator:
    """Maximum depth, maximum wet speed, maximum wet momentum flux and arrival time of every column
    over a stream of frames."""

    def __init__(self, ncol: int, wet_threshold: float, interpolation: str = "linear"):
        self.thr = float(wet_threshold)
        self.interp = interpolation
        self.max_depth = np.zeros(ncol)
        self.max_speed = np.zeros(ncol)
        self.max_flux = np.zeros(ncol)
        self.arrival = np.full(ncol, np.nan)
        self.prev_depth = None
        self.prev_time = None
        self.times: list[float] = []

    def add(self, time: float, depth: np.ndarray, speed: np.ndarray) -> None:
        np.maximum(self.max_depth, depth, out=self.max_depth)
        wet = depth > self.thr
        np.maximum(self.max_speed, np.where(wet, speed, 0.0), out=self.max_speed)
        np.maximum(self.max_flux, np.where(wet, depth * speed * speed, 0.0), out=self.max_flux)
        new = wet & np.isnan(self.arrival)
        if new.any():
            if self.prev_depth is None or self.interp == "frame":
                self.arrival[new] = time
            else:
                d0, d1 = self.prev_depth[new], depth[new]
                # d0 <= thr < d1 (the cell was dry in the previous frame): the crossing time
                frac = (self.thr - d0) / (d1 - d0)
                self.arrival[new] = self.prev_time + frac * (time - self.prev_time)
        self.prev_depth = depth
        self.prev_time = time
        self.times.append(time)


def resolve_bin_size(settings: Settings, frame: Frame, spec: GridSpec, source="config products") -> float:
    b = settings.bin_size if settings.bin_size is not None else max(2.0 * frame.dx, spec.dx)
    if b < frame.dx * (1 - 1e-9):
        raise CCDError(source, f"bin_size={b} m is smaller than the particle spacing {frame.dx} m "
                       f"({frame.path})", fix="use a bin_size >= the particle spacing, or null")
    return float(b)


def load_base(elevation_path, buildings_grid_path=None):
    """(GridSpec, crs, surface array, elevation history) from the CCD grids of the case."""
    ds = read_grid(elevation_path, ["elevation"])
    spec = ds.attrs["grid_spec"]
    surface = ds["elevation"].values.astype(np.float64)
    if buildings_grid_path is not None:
        bg = read_grid(buildings_grid_path, ["surface"])
        if bg.attrs["grid_spec"] != spec:
            raise CCDError(buildings_grid_path, f"grid {bg.attrs['grid_spec']} differs from the "
                           f"elevation grid {spec} ({elevation_path})",
                           fix="rasterise the buildings on the elevation grid (rule rasterise_buildings)")
        surface = bg["surface"].values.astype(np.float64)
    if not np.all(np.isfinite(surface)):
        raise CCDError(buildings_grid_path or elevation_path, "surface has non-finite values")
    return spec, ds.attrs["crs"], surface, ds.attrs.get("history", "")


def column_series(sph_dir, spec: GridSpec, surface: np.ndarray, settings: Settings,
                  masses: np.ndarray | None = None, progress_every: int = 20):
    """Stream the frames of ``sph_dir``: yield ``(columns, frame, depth, speed, counts)`` per frame.

    ``counts`` = (attached, detached, outside) particles. The columns are set up from the first frame
    (its dim, particle spacing and h) and are the same object for every frame.
    """
    cols = base = gap = None
    files = list_frames(sph_dir)
    for k, fr in enumerate(iter_frames(sph_dir)):
        if cols is None:
            b = resolve_bin_size(settings, fr, spec)
            cols = Columns(spec, b, fr.dim)
            base = cols.base(surface)
            gap = settings.contiguity_gap if settings.contiguity_gap is not None else 2.0 * fr.h
            cols.base_values = base
            cols.info = {"bin_size": b, "contiguity_gap": gap, "dim": fr.dim,
                         "particle_spacing": fr.dx, "columns": [cols.ncx, cols.ncy]}
            log.info("%d frames; dim=%d, particle spacing %g m, bins %g m (%d x %d columns), "
                     "contiguity gap %g m, wet threshold %g m", len(files), fr.dim, fr.dx, b,
                     cols.ncx, cols.ncy, gap, settings.wet_threshold)
        elif fr.dim != cols.dim:
            raise CCDError(fr.path, f"dim={fr.dim} differs from the first frame's {cols.dim}")
        m = frame_masses(fr, masses)
        depth, speed, na, nd, no = column_fields(fr.x, fr.y, fr.z, fr.vx, fr.vy, fr.rho, m, cols,
                                                 base, gap)
        if k % progress_every == 0 or k == len(files) - 1:
            log.info("frame %d/%d t=%.4g s: %d particles attached, %d detached (spray), %d outside "
                     "the grid", k + 1, len(files), fr.time, na, nd, no)
        yield cols, fr, depth, speed, (na, nd, no)


def accumulate(sph_dir, spec: GridSpec, surface: np.ndarray, settings: Settings,
               masses: np.ndarray | None = None):
    """All frames of ``sph_dir`` into one :class:`Accumulator`; returns (Columns, Accumulator, info)."""
    cols = acc = None
    info = {"frames": 0, "attached_max": 0, "detached_max": 0, "outside_max": 0}
    for cols, fr, depth, speed, (na, nd, no) in column_series(sph_dir, spec, surface, settings,
                                                               masses):
        if acc is None:
            acc = Accumulator(cols.size, settings.wet_threshold, settings.arrival_interpolation)
        acc.add(fr.time, depth, speed)
        info["frames"] += 1
        info["attached_max"] = max(info["attached_max"], na)
        info["detached_max"] = max(info["detached_max"], nd)
        info["outside_max"] = max(info["outside_max"], no)
    info.update(cols.info)
    info["t_first"], info["t_last"] = acc.times[0], acc.times[-1]
    return cols, acc, info


# --------------------------------------------------------------------------------------------------
# buildings
# --------------------------------------------------------------------------------------------------

def building_statistics(layer, spec: GridSpec, max_depth, max_speed, arrival, building_id,
                        ring_width: float, max_flux) -> list[dict]:
    """Per bid: the flow in the ring of width ``ring_width`` (m) around the footprint (module docstring)."""
    if not ring_width > 0:
        raise CCDError("config products", f"building_ring_width={ring_width} must be positive (m)")
    bids = np.asarray(layer.attrs["bid"]).astype(np.int64)
    heights = np.asarray(layer.attrs["height"], float)
    collapsed = layer.attrs.get("collapsed")
    free = np.asarray(building_id) < 0
    x, y = spec.x, spec.y
    rows = []
    for bid in np.unique(bids):
        idx = np.flatnonzero(bids == bid)
        parts = [layer.geometries[i] for i in idx]
        foot = shapely.union_all(parts)
        ring = foot.buffer(ring_width).difference(foot)
        xmin, ymin, xmax, ymax = ring.bounds
        i0, i1 = int(np.searchsorted(x, xmin, "left")), int(np.searchsorted(x, xmax, "right"))
        j0, j1 = int(np.searchsorted(y, ymin, "left")), int(np.searchsorted(y, ymax, "right"))
        row = {"bid": int(bid), "n_cells": 0, "max_depth_m": math.nan, "max_speed_m_s": math.nan,
               "arrival_time_s": math.nan, "height_m": float(heights[idx].max()),
               "max_momentum_flux_m3_s2": math.nan}
        if collapsed is not None:
            row["collapsed"] = int(bool(np.asarray(collapsed)[idx].any()))
        if i1 > i0 and j1 > j0:
            X, Y = np.meshgrid(x[i0:i1], y[j0:j1])
            sel = shapely.contains_xy(ring, X, Y) & free[j0:j1, i0:i1]
            if sel.any():
                d = max_depth[j0:j1, i0:i1][sel]
                s = max_speed[j0:j1, i0:i1][sel]
                a = arrival[j0:j1, i0:i1][sel]
                row.update(n_cells=int(sel.sum()), max_depth_m=float(d.max()),
                           max_speed_m_s=float(s.max()),
                           max_momentum_flux_m3_s2=float(max_flux[j0:j1, i0:i1][sel].max()),
                           arrival_time_s=float(np.nanmin(a)) if np.isfinite(a).any() else math.nan)
        rows.append(row)
    return rows


def write_building_csv(path, rows: list[dict]) -> Path:
    """CSV keyed by bid (columns :data:`BUILDING_COLUMNS`, then ``collapsed`` where known; empty
    cell = no value), atomically."""
    path = Path(path)
    columns = BUILDING_COLUMNS + (("collapsed",) if rows and "collapsed" in rows[0] else ())
    with atomic_path(path) as tmp:
        with open(tmp, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(columns)
            for r in rows:
                w.writerow([_fmt(r[c]) for c in columns])
    return path


def _fmt(v):
    if isinstance(v, float):
        return "" if not math.isfinite(v) else f"{v:.6g}"
    return v


# --------------------------------------------------------------------------------------------------
# the rule
# --------------------------------------------------------------------------------------------------

def map_inundation(sph_dir, particles_path, elevation_path, buildings_grid_path, buildings_path,
                   out_grid, out_buildings, settings: Settings, ring_width: float = 2.0,
                   case: str = "", rule: str = "map_inundation", params: dict | None = None):
    """Compute the three GRID layers of one case and the per-building table; returns an info dict."""
    spec, crs, surface, elev_hist = load_base(elevation_path, buildings_grid_path)
    masses = read_masses(particles_path) if particles_path is not None else None
    cols, acc, info = accumulate(sph_dir, spec, surface, settings, masses)
    max_depth = cols.to_grid(acc.max_depth)
    max_speed = cols.to_grid(acc.max_speed)
    arrival = cols.to_grid(acc.arrival)
    max_flux = cols.to_grid(acc.max_flux)
    inputs = [str(p) for p in (sph_dir, particles_path, elevation_path, buildings_grid_path,
                               buildings_path) if p is not None]
    hist = [h for h in (elev_hist, history_line(rule, inputs, params or {
        "wet_threshold": settings.wet_threshold, "bin_size": settings.bin_size,
        "contiguity_gap": settings.contiguity_gap, "arrival_interpolation":
        settings.arrival_interpolation, "building_ring_width": ring_width, "case": case})) if h]
    write_grid(out_grid, spec, {"max_depth": max_depth, "max_speed": max_speed,
                                "arrival_time": arrival, "max_momentum_flux": max_flux}, crs,
               history=hist,
               attrs={"case": case, "method": METHOD_TEXT, "wet_threshold_m": settings.wet_threshold,
                      "bin_size_m": info["bin_size"], "contiguity_gap_m": info["contiguity_gap"],
                      "arrival_interpolation": settings.arrival_interpolation,
                      "n_frames": info["frames"], "time_first_frame_s": info["t_first"],
                      "time_last_frame_s": info["t_last"], "sph_dim": info["dim"],
                      "particle_spacing_m": info["particle_spacing"]},
               layer_attrs={
                   "max_depth": {"comment": "0 where no attached water ever came; sampled at frame times"},
                   "max_speed": {"comment": "maximum over the frames where depth > wet_threshold; 0 "
                                            "where never wet"},
                   "arrival_time": {"comment": "NaN where the depth never exceeds wet_threshold",
                                    "wet_threshold_m": settings.wet_threshold},
                   "max_momentum_flux": {"comment": "maximum over the wet frames of depth x speed^2 "
                                                    "(FEMA P-646 drag force scale); 0 where never "
                                                    "wet"}})
    wet = np.isfinite(arrival)
    log.info("%s: wet vertices %d of %d; max depth %.3g m, max speed %.3g m/s, arrival %s",
             case or out_grid, int(wet.sum()), wet.size, float(max_depth.max()),
             float(max_speed.max()),
             f"{np.nanmin(arrival):.4g}..{np.nanmax(arrival):.4g} s" if wet.any() else "never")
    if out_buildings is not None:
        layer = read_buildings(buildings_path)
        bid_grid = read_grid(buildings_grid_path, ["building_id"])["building_id"].values \
            if buildings_grid_path is not None else np.full((spec.ny, spec.nx), -1)
        rows = building_statistics(layer, spec, max_depth, max_speed, arrival, bid_grid, ring_width,
                                   max_flux)
        write_building_csv(out_buildings, rows)
        info["buildings"] = len(rows)
        log.info("%d buildings: %d with a wet ring", len(rows),
                 sum(1 for r in rows if math.isfinite(r["arrival_time_s"])))
    return info


if __name__ == "__main__" and "snakemake" in globals():
    from scripts._common import setup_logging, snakemake_log

    smk = snakemake  # noqa: F821 -- injected by Snakemake
    setup_logging(snakemake_log(smk))
    p = dict(smk.params.items())
    map_inundation(Path(smk.input.frames).parent, smk.input.particles, smk.input.elevation,
                   smk.input.building_grid,
                   smk.input.buildings, smk.output.grid, smk.output.buildings,
                   Settings.from_params(p), ring_width=p["building_ring_width"],
                   case=smk.wildcards.case, rule=smk.rule, params=p)
