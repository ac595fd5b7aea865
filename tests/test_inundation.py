"""Results back into CCD (scripts/map_inundation.py, scripts/compare_cases.py) on synthetic frames with
known answers. Frames are written by the solver's own FrameWriter (solvers/sph/output.py), so a change
of the frame format breaks these tests rather than the pipeline.

Geometry used throughout: a 1 m CCD grid, particles on a 2 m lattice (the default scenario's ratio).
The default bin is then 4 m (2 spacings: 4 x 4 grid vertices and 2 x 2 particle columns per column);
tests that count particle columns at a front use bins of 2 m (one particle column each).
"""

import csv
import math
from types import SimpleNamespace

import numpy as np
import pytest
from shapely.geometry import box

from ccd import BuildingLayer, CCDError, GridSpec, read_grid, resolve_crs, write_buildings, write_grid
from ccd.layers import GRID_LAYERS
from scripts.compare_cases import compare_cases
from scripts.map_inundation import (Columns, Settings, column_fields, list_frames, map_inundation,
                                    read_frame)
from solvers.sph.output import FrameWriter
from solvers.sph.particle_file import write_particle_file

CRS = "EPSG:32756"
X0, Y0 = 1000.0, 2000.0
SPEC = GridSpec(X0, Y0, 1.0, 41, 21)          # x 1000..1040, y 2000..2020 (vertices)
S = 2.0                                       # particle spacing (m)
H_SMOOTH = 1.3 * S                            # h; contiguity gap 2h = 5.2 m
RHO0 = 1000.0


# ---------------------------------------------------------------------------------------- helpers

def write_frames(out, frames, dim=3, dx=S, h=H_SMOOTH):
    """Write frames [(time, {x, y, z, vx, vy, vz, rho, pid}), ...] with the solver's FrameWriter."""
    fw = FrameWriter(out, vtk=False)
    for k, (t, a) in enumerate(frames):
        n = len(a["x"])
        st = SimpleNamespace(kind=np.zeros(n, np.int8), halo=np.zeros(n, np.int8),
                             pid=np.asarray(a.get("pid", np.arange(n)), np.int64),
                             **{f: np.asarray(a.get(f, np.zeros(n)), float)
                                for f in ("x", "y", "z", "vx", "vy", "vz")},
                             rho=np.asarray(a.get("rho", np.full(n, RHO0)), float),
                             mass=np.asarray(a.get("mass", np.full(n, RHO0 * dx ** dim)), float))
        sim = SimpleNamespace(state=st, t=float(t), step_count=k, dim=dim, dx=dx, h=h, rho0=RHO0,
                              c0=50.0, pressure=lambda st=st: np.zeros(st.x.size))
        fw.write(sim, k)
    return out


def write_particles(path, n_fluid, mass, dim=3, dx=S):
    """A particle file whose first n_fluid particles are fluid with the given masses (kg)."""
    n = n_fluid + 1   # plus one boundary particle (id n_fluid): frames never hold it
    arrays = {k: np.zeros(n) for k in ("x", "y", "z", "vx", "vy", "vz")}
    arrays["rho"] = np.full(n, RHO0)
    arrays["mass"] = np.append(np.broadcast_to(mass, (n_fluid,)), RHO0 * dx ** dim)
    arrays["kind"] = np.append(np.zeros(n_fluid, np.int8), 1)
    return write_particle_file(path, arrays, {"dx": dx, "h": 1.3 * dx, "rho0": RHO0, "c0": 50.0,
                                              "dim": dim})


def write_base(tmp_path, spec=SPEC, elevation=None, buildings=(), heights=()):
    """elevation.nc, buildings_test.shp/.nc (rasterised by arrow v) on ``spec``; returns their paths."""
    from scripts.rasterise_buildings import rasterise_buildings

    elev = np.zeros((spec.ny, spec.nx)) if elevation is None else elevation
    ep = write_grid(tmp_path / "elevation.nc", spec, {"elevation": elev}, CRS, history="test")
    n = len(buildings)
    layer = BuildingLayer(list(buildings), {
        "bid": np.arange(1, n + 1), "src_id": np.array([f"b{i}" for i in range(n)], object),
        "area": np.array([b.area for b in buildings]), "height": np.asarray(heights, float),
        "storeys": np.ones(n, int), "h_source": np.array(["measured"] * n, object),
        "type": np.array([""] * n, object)}, resolve_crs(CRS))
    shp = write_buildings(tmp_path / "buildings_test.shp", layer)
    bg = tmp_path / "buildings_test.nc"
    rasterise_buildings(shp, ep, bg, case="test")
    return ep, shp, bg


def lattice_block(xmin, xmax, ymin, ymax, layers, ground=0.0, s=S):
    """Particles of a lattice block as build_particles places them: columns at x0 + i s, y0 + j s,
    levels (k + 1) s above a ground at a lattice level (k = 0..layers-1)."""
    xs = np.arange(X0, xmax, s)
    xs = xs[xs >= xmin]
    ys = np.arange(Y0, ymax, s)
    ys = ys[ys >= ymin]
    zs = ground + s * (np.arange(layers) + 1)
    x, y, z = np.meshgrid(xs, ys, zs, indexing="ij")
    return x.ravel(), y.ravel(), z.ravel()


def run_map(tmp_path, sph, particles, base, settings=Settings(), ring=2.0):
    ep, shp, bg = base
    out = tmp_path / "inundation_test.nc"
    csvp = tmp_path / "inundation_buildings_test.csv"
    map_inundation(sph, particles, ep, bg, shp, out, csvp, settings, ring_width=ring, case="test")
    ds = read_grid(out, ["max_depth", "max_speed", "arrival_time"])
    with open(csvp, newline="") as f:
        rows = {int(r["bid"]): r for r in csv.DictReader(f)}
    return ds, rows


def far_building():
    """A building in the dry north-east corner (keeps the SHAPE layer non-empty)."""
    return box(1035.5, 2015.5, 1038.5, 2018.5)


# ------------------------------------------------------------------------------- depth of a block

def test_volume_depth_of_a_still_block_equals_its_height(tmp_path):
    """A lattice block of n = 3 layers at s = 2 m is H = n s = 6 m of water. Volume depth is
    sum(m/rho)/b^2 = n s^3 (rho0/rho) / s^2 exactly, so it differs from H only by the compression
    rho/rho0 - 1. The hydrostatic Tait density rho0 (1 + 7 g d / c0^2)^(1/7) at a depth d <= H is
    below rho0 (1 + g H / c0^2) ((1 + e)^(1/7) <= 1 + e/7), so |d/H - 1| <= g H / c0^2
    = 9.81 * 6 / 50^2 = 2.4 %: the tolerance is that bound, and the mean is checked exactly."""
    x, y, z = lattice_block(1000, 1020, 2000, 2020, 3)
    c0, g, H = 50.0, 9.81, 3 * S
    b_coef = c0 ** 2 * RHO0 / 7.0
    rho = RHO0 * (1 + RHO0 * g * (H - z + 0.5 * S) / b_coef) ** (1 / 7)
    mass = RHO0 * S ** 3 * np.ones(x.size)     # build_particles' convention: m = rho0 s^3
    sph = write_frames(tmp_path / "sph", [(0.0, {"x": x, "y": y, "z": z, "rho": rho})])
    parts = write_particles(tmp_path / "p.nc", x.size, mass)
    ds, _ = run_map(tmp_path, sph, parts, write_base(tmp_path, buildings=[far_building()],
                                                     heights=[5.0]))
    d = ds["max_depth"].values
    X, Y = np.meshgrid(ds["x"].values, ds["y"].values)
    wet = (X < 1019.5) & (Y < 2019.5)    # the columns up to edges 1019.5, 2019.5 hold the block
    bound = g * H / c0 ** 2
    assert np.all(np.abs(d[wet] / H - 1) <= bound), (d[wet].min(), d[wet].max())
    # and exactly n s^3 mean(rho0/rho) / s^2 (volume bookkeeping, float32 storage)
    expect = (RHO0 / rho).reshape(-1, 3).sum(1).mean() * S
    assert abs(d[wet].mean() - expect) < 1e-5 * H
    assert np.all(d[~wet] == 0)


@pytest.mark.parametrize("b", [2.0, 4.0])
def test_volume_depth_with_coarser_bins_and_offset_block(tmp_path, b):
    """Bins of 2 and 4 m over a 2 m lattice hold 1 and 4 particle columns: the depth of every full
    bin is exactly n s (rho = rho0), with the 1 m grid vertices each taking their column's value."""
    x, y, z = lattice_block(1000, 1024, 2000, 2020, 2)
    cols = Columns(SPEC, b)
    base = cols.base(np.zeros((SPEC.ny, SPEC.nx)))
    m = np.full(x.size, RHO0 * S ** 3)
    depth, speed, na, nd, no = column_fields(x, y, z, np.zeros_like(x), np.zeros_like(x),
                                             np.full(x.size, RHO0), m, cols, base, 2 * H_SMOOTH)
    assert (na, nd, no) == (x.size, 0, 0)
    full = depth.reshape(cols.ncy, cols.ncx)
    # column edges at 999.5 + k b: the block (x < 1024, particles up to 1022) fills the columns
    # whose edges lie within [999.5, 1023.5]; in y every column is full (lattice 2000..2018)
    nfull = int((1023.5 - 999.5) // b)
    ny_full = int(((2018 + 0.5 * S) - 1999.5) // b)   # columns whose whole span holds lattice rows
    np.testing.assert_allclose(full[:ny_full, :nfull], 2 * S, rtol=1e-12)
    # total volume is conserved exactly whatever the bins
    assert abs(depth.sum() * cols.area - x.size * S ** 3) < 1e-6


def test_volume_is_conserved_for_jittered_particles():
    """Particle columns jittered off the lattice (each stack moved as a whole, so it still stands on
    the ground): per-bin depths scatter, the total volume does not."""
    rng = np.random.default_rng(3)
    x, y, z = lattice_block(1002, 1030, 2002, 2018, 3)       # z is the fastest index: stacks of 3
    x = x + np.repeat(rng.uniform(-0.9, 0.9, x.size // 3), 3)
    y = y + np.repeat(rng.uniform(-0.9, 0.9, x.size // 3), 3)
    cols = Columns(SPEC, 2.0)
    base = cols.base(np.zeros((SPEC.ny, SPEC.nx)))
    rho = RHO0 * (1 + rng.uniform(-0.01, 0.01, x.size))
    m = np.full(x.size, RHO0 * S ** 3)
    depth, *_ = column_fields(x, y, z, 0 * x, 0 * x, rho, m, cols, base, 2 * H_SMOOTH)
    assert abs(depth.sum() * cols.area - (m / rho).sum()) < 1e-9 * (m / rho).sum()


def test_spray_and_detached_particles_are_not_water():
    """Particles above a gap larger than 2h, or over dry ground higher than 2h, are spray; a lone
    particle resting on the ground (a one-layer film) is water."""
    x, y, z = lattice_block(1000, 1010, 2000, 2010, 2)
    n_block = x.size
    # spray: 6 m above the block top (gap 6 > 5.2) and 8 m above dry ground; a film particle at 1 m
    xs = np.r_[x, 1004.0, 1030.0, 1034.0]
    ys = np.r_[y, 2004.0, 2010.0, 2010.0]
    zs = np.r_[z, 2 * S + 6.0, 8.0, 1.0]
    cols = Columns(SPEC, 2.0)
    base = cols.base(np.zeros((SPEC.ny, SPEC.nx)))
    depth, speed, na, nd, no = column_fields(xs, ys, zs, np.ones_like(xs), 0 * xs,
                                             np.full(xs.size, RHO0), np.full(xs.size, RHO0 * S ** 3),
                                             cols, base, 2 * H_SMOOTH)
    assert (na, nd, no) == (n_block + 1, 2, 0)
    grid = cols.to_grid(depth)
    assert grid[4, 4] == pytest.approx(2 * S)        # the block column under the spray: 2 layers
    assert grid[10, 30] == 0.0                        # spray over dry ground
    assert grid[10, 34] == pytest.approx(S)           # film: s^3 / s^2
    # a particle outside the grid is counted, not binned
    *_, no = column_fields(np.r_[xs, 900.0], np.r_[ys, 2000.0], np.r_[zs, 1.0], np.r_[xs, 0] * 0,
                           np.r_[xs, 0] * 0, np.full(xs.size + 1, RHO0),
                           np.full(xs.size + 1, RHO0 * S ** 3), cols, base, 2 * H_SMOOTH)
    assert no == 1


def test_water_on_a_roof_counts_from_the_roof(tmp_path):
    """The column base is the highest surface in the column, so water standing on a 6 m roof is
    attached (lowest particle 2 m above the roof) while the same particle over open ground is spray."""
    roof = box(1009.5, 2009.5, 1013.5, 2013.5)     # vertices 1010..1013 x 2010..2013, bins 1009.5..
    _, _, bg = write_base(tmp_path, buildings=[roof], heights=[6.0])
    surface = read_grid(bg, ["surface"])["surface"].values
    cols = Columns(SPEC, 2.0)
    base = cols.base(surface)
    xs = np.array([1010.0, 1020.0])
    zs = np.array([8.0, 8.0])
    depth, _, na, nd, _ = column_fields(xs, np.full(2, 2010.0), zs, 0 * xs, 0 * xs,
                                        np.full(2, RHO0), np.full(2, RHO0 * S ** 3), cols, base,
                                        2 * H_SMOOTH)
    assert (na, nd) == (1, 1)
    assert cols.to_grid(depth)[10, 10] == pytest.approx(S)


# ----------------------------------------------------------------------------- a moving front

def moving_front_frames(U=2.0, dt=1.0, nframes=9, xs=1000.0, H_layers=2, vy=0.0):
    """A block x < xs + U t (front), height 2 layers, moving at U along x; lattice particles at
    x = front - (i + 1/2) s. Returns the frame list and the front positions."""
    frames, fronts = [], []
    for k in range(nframes):
        t = k * dt
        front = xs + U * t
        xp = front - (np.arange(200) + 0.5) * S
        xp = xp[xp >= X0 - 0.5]
        ys = np.arange(Y0, Y0 + 20.1, S)
        zs = S * (np.arange(H_layers) + 1)
        x, y, z = np.meshgrid(xp, ys, zs, indexing="ij")
        n = x.size
        frames.append((t, {"x": x.ravel(), "y": y.ravel(), "z": z.ravel(),
                           "vx": np.full(n, U), "vy": np.full(n, vy), "pid": np.arange(n)}))
        fronts.append(front)
    return frames, np.array(fronts)


@pytest.mark.parametrize("mode", ["frame", "linear"])
def test_moving_front_arrival_max_depth_and_speed(tmp_path, mode):
    """Front moving at U = 2 m/s from x = 1002.8 m (frames every 1 s, t = 0..8 s; off the grid's
    half-cell lattice so that the column edges 999.5 + 2k, not 1000 + 2k, decide). A column is wet as
    soon as its first particle (at front - s/2) is in it, so in 'frame' mode the arrival at a vertex
    is exactly the first frame time with front - s/2 >= the west edge of the vertex's column; in
    'linear' mode it lies between that frame and the previous one. Max depth = 2 layers = 4 m and
    max speed = |(U, vy)| wherever the water came; beyond the last front NaN / 0."""
    U, vy, dt = 2.0, 1.5, 1.0
    frames, fronts = moving_front_frames(U=U, dt=dt, xs=1002.8, vy=vy)
    sph = write_frames(tmp_path / "sph", frames)
    nmax = max(len(f[1]["x"]) for f in frames)
    parts = write_particles(tmp_path / "p.nc", nmax, RHO0 * S ** 3)
    ds, _ = run_map(tmp_path, sph, parts, write_base(tmp_path, buildings=[box(1035.5, 2015.5,
                                                                              1038.5, 2018.5)],
                                                     heights=[3.0]),
                    Settings(wet_threshold=0.5, bin_size=2.0, arrival_interpolation=mode))
    x = ds["x"].values
    arr = ds["arrival_time"].values[5]           # a row away from the far building
    dmax = ds["max_depth"].values[5]
    smax = ds["max_speed"].values[5]
    times = np.array([f[0] for f in frames])
    edge = 999.5 + np.floor((x - 999.5) / 2.0) * 2.0     # west edge of each vertex's column
    reached = fronts[-1] - 0.5 * S >= edge
    first = np.array([times[np.argmax(fronts - 0.5 * S >= e)] if r else np.nan
                      for e, r in zip(edge, reached)])
    if mode == "frame":
        np.testing.assert_array_equal(arr[reached], first[reached])
    else:
        lo = np.maximum(first - dt, 0.0)
        assert np.all(arr[reached] <= first[reached] + 1e-6)
        assert np.all(arr[reached] >= lo[reached] - 1e-6)
        # the linear crossing of depth 0 -> 4 m at threshold 0.5 m: 1/8 of the way
        later = reached & (first > 0)
        np.testing.assert_allclose(arr[later], first[later] - dt + dt * 0.5 / 4.0, atol=1e-5)
    # within one bin of the analytic front x = 1001 + U t
    ta = (x - 1002.8) / U
    assert np.all(np.abs(arr[reached] - np.maximum(ta[reached], 0)) <= 2 * S / U + dt + 1e-6)
    assert np.all(np.isnan(arr[~reached]))
    np.testing.assert_allclose(dmax[reached], 2 * S, rtol=1e-6)
    assert np.all(dmax[~reached] == 0)
    np.testing.assert_allclose(smax[reached], math.hypot(U, vy), rtol=1e-6)
    assert np.all(smax[~reached] == 0)
    # momentum flux d u^2: 2 layers (4 m) at |(U, vy)| = 2.5 m/s -> 25 m3/s2 wherever it came
    fmax = ds["max_momentum_flux"].values[5]
    np.testing.assert_allclose(fmax[reached], 2 * S * (U ** 2 + vy ** 2), rtol=1e-5)
    assert np.all(fmax[~reached] == 0)


def test_output_grid_contract(tmp_path):
    """Layer names, units, long names, CRS, grid, NaN fill and provenance of the output GRID."""
    frames, _ = moving_front_frames(nframes=3)
    sph = write_frames(tmp_path / "sph", frames)
    parts = write_particles(tmp_path / "p.nc", len(frames[-1][1]["x"]), RHO0 * S ** 3)
    base = write_base(tmp_path, buildings=[far_building()], heights=[4.0])
    ds, _ = run_map(tmp_path, sph, parts, base)
    elev = read_grid(base[0])
    assert ds.attrs["grid_spec"] == elev.attrs["grid_spec"]
    assert ds.attrs["crs"].equals(resolve_crs(CRS))
    for name in ("max_depth", "max_speed", "arrival_time", "max_momentum_flux"):
        v = ds[name]
        assert v.dtype == np.float32
        assert (v.attrs["units"], v.attrs["long_name"]) == GRID_LAYERS[name]
        assert v.attrs["grid_mapping"] == "crs"
    assert ds["max_speed"].attrs["units"] == "m s-1"
    assert np.isnan(ds["arrival_time"].values).any() and np.isfinite(ds["arrival_time"].values).any()
    assert "NaN" in ds["arrival_time"].attrs["comment"]
    assert "rule=map_inundation" in ds.attrs["history"]
    assert ds.attrs["n_frames"] == 3 and ds.attrs["bin_size_m"] == 4.0     # default: 2 particle spacings
    assert ds.attrs["contiguity_gap_m"] == pytest.approx(2 * H_SMOOTH)
    import netCDF4
    with netCDF4.Dataset(tmp_path / "inundation_test.nc") as nc:
        assert math.isnan(nc["arrival_time"].getncattr("_FillValue"))


def test_two_dimensional_frames_fill_every_row(tmp_path):
    """A 2D run (x-z plane, mass per unit width) maps onto every grid row; depth = sum(m/rho)/b."""
    xs = np.arange(X0, 1011.0, S)
    zs = S * (np.arange(3) + 1)
    x, z = (a.ravel() for a in np.meshgrid(xs, zs, indexing="ij"))
    sph = write_frames(tmp_path / "sph", [(0.0, {"x": x, "z": z, "vx": np.full(x.size, 1.0)})], dim=2)
    parts = write_particles(tmp_path / "p.nc", x.size, RHO0 * S ** 2, dim=2)
    ds, _ = run_map(tmp_path, sph, parts, write_base(tmp_path, buildings=[far_building()],
                                                     heights=[4.0]))
    d = ds["max_depth"].values
    np.testing.assert_allclose(d[:, :12], 3 * S, rtol=1e-6)   # columns to edge 1011.5
    assert np.all(d[:, 12:] == 0)
    assert np.all(d == d[0])
    np.testing.assert_allclose(ds["max_speed"].values[:, :12], 1.0, rtol=1e-6)


# ------------------------------------------------------------------------------------- buildings

def test_building_ring_statistics(tmp_path):
    """Building A [1010.5, 1015.5] x [2005.5, 2010.5] (vertices 1011..1015 x 2006..2010). Its 2 m ring
    holds the vertices within 2 m outside it: the 9 x 9 vertices 1009..1017 x 2004..2012 minus its
    25 own, minus the 4 corners at distance sqrt(1.5^2 + 1.5^2) = 2.12 m, = 52; building B
    [1016.5, 1018.5] x [2007.5, 2009.5] covers 2 of them (1017 x 2008, 2009): 50 free vertices.
    Water 4 m deep (2 layers) moving at 0.5 m/s fills x < 1010: columns up to edge 1009.5 (vertex
    x <= 1009), so A's ring is wet with max depth 4 m, max speed 0.5 m/s, arrival t = 0; B's ring
    (x >= 1014.5) is dry: depth 0, speed 0, arrival empty; C in the dry corner likewise."""
    A = box(1010.5, 2005.5, 1015.5, 2010.5)
    B = box(1016.5, 2007.5, 1018.5, 2009.5)
    C = far_building()
    x, y, z = lattice_block(1000, 1010, 2000, 2021, 2)
    frames = [(t, {"x": x + 0.0, "y": y, "z": z, "vx": np.full(x.size, 0.5)}) for t in (0.0, 1.0)]
    sph = write_frames(tmp_path / "sph", frames)
    parts = write_particles(tmp_path / "p.nc", x.size, RHO0 * S ** 3)
    base = write_base(tmp_path, buildings=[A, B, C], heights=[8.0, 5.0, 4.0])
    ds, rows = run_map(tmp_path, sph, parts, base, Settings(bin_size=2.0), ring=2.0)
    a, b, c = rows[1], rows[2], rows[3]
    assert int(a["n_cells"]) == 50
    assert float(a["max_depth_m"]) == pytest.approx(4.0, rel=1e-6)
    assert float(a["max_speed_m_s"]) == pytest.approx(0.5, rel=1e-6)
    assert float(a["max_momentum_flux_m3_s2"]) == pytest.approx(4.0 * 0.5 ** 2, rel=1e-5)
    assert float(a["arrival_time_s"]) == 0.0
    assert int(b["n_cells"]) > 0 and float(b["max_depth_m"]) == 0.0 and b["arrival_time_s"] == ""
    assert c["arrival_time_s"] == "" and float(c["max_speed_m_s"]) == 0.0
    assert [float(r["height_m"]) for r in (a, b, c)] == [8.0, 5.0, 4.0]
    assert "collapsed" not in a               # the intact layer has no damage attributes
    # a ring narrower than half a cell may hold no vertex: empty values, not an error
    _, rows2 = run_map(tmp_path, sph, parts, base, Settings(bin_size=2.0), ring=0.2)
    assert int(rows2[1]["n_cells"]) == 0 and rows2[1]["max_depth_m"] == ""


# ------------------------------------------------------------------------------------- bad input

def test_missing_frames_folder_names_it(tmp_path):
    base = write_base(tmp_path, buildings=[far_building()], heights=[4.0])
    with pytest.raises(CCDError, match=r"sph/frames: the SPH frames folder does not exist"):
        run_map(tmp_path, tmp_path / "sph", None, base)
    (tmp_path / "sph" / "frames").mkdir(parents=True)
    with pytest.raises(CCDError, match=r"no frame_\*\.nc"):
        list_frames(tmp_path / "sph")


def test_bad_frames_and_settings_are_named(tmp_path):
    frames, _ = moving_front_frames(nframes=2)
    sph = write_frames(tmp_path / "sph", frames)
    base = write_base(tmp_path, buildings=[far_building()], heights=[4.0])
    # a bin finer than the particle spacing is refused
    with pytest.raises(CCDError, match=r"bin_size=1.0 m is smaller than the particle spacing"):
        run_map(tmp_path, sph, None, base, Settings(bin_size=1.0))
    with pytest.raises(CCDError, match="wet_threshold"):
        Settings.from_params({"wet_threshold": 0.0})
    # frames carry their particles' masses (an inflow creates particles the particle file lacks):
    # a particle file of another run then does not matter ...
    small = write_particles(tmp_path / "small.nc", 3, RHO0 * S ** 3)
    (tmp_path / "with_mass").mkdir()
    run_map(tmp_path / "with_mass", sph, small, base)
    # ... but frames of an older version take the masses from the particle file, and one of
    # another run (too few particles) is named with the frame
    import xarray as xr
    for f in sorted((sph / "frames").glob("frame_*.nc")):
        with xr.open_dataset(f) as ds:
            old = ds.load().drop_vars("mass")
        old.to_netcdf(f)
    with pytest.raises(CCDError, match=r"frame_00000\d.nc: particle ids up to \d+ but the particle file has 4"):
        run_map(tmp_path, sph, small, base)
    # times out of order (a stale frame left from another run)
    import shutil
    shutil.copy(sph / "frames" / "frame_000000.nc", sph / "frames" / "frame_000002.nc")
    with pytest.raises(CCDError, match=r"frame_000002.nc: frame time 0.0 s does not come after"):
        run_map(tmp_path, sph, None, base)
    # a frame without rho
    import xarray as xr
    with xr.open_dataset(sph / "frames" / "frame_000001.nc") as f:
        bad = f.load().drop_vars("rho")
    bad.to_netcdf(tmp_path / "bad.nc")
    with pytest.raises(CCDError, match=r"bad.nc: frame variables \['rho'\] are missing"):
        read_frame(tmp_path / "bad.nc")


# --------------------------------------------------------------------------------- difference

def test_difference_layer_damaged_minus_intact(tmp_path):
    spec = GridSpec(X0, Y0, 1.0, 4, 3)
    nan = np.nan
    intact = {"max_depth": np.full((3, 4), 1.0), "max_speed": np.full((3, 4), 2.0),
              "arrival_time": np.array([[5, 6, nan, nan]] * 3, float),
              "max_momentum_flux": np.full((3, 4), 4.0)}
    damaged = {"max_depth": np.full((3, 4), 1.5), "max_speed": np.full((3, 4), 1.0),
               "arrival_time": np.array([[4, nan, 7, nan]] * 3, float),
               "max_momentum_flux": np.full((3, 4), 1.5)}
    pi = write_grid(tmp_path / "inundation_intact.nc", spec, intact, CRS, history="t")
    pd = write_grid(tmp_path / "inundation_damaged.nc", spec, damaged, CRS, history="t")
    compare_cases(pi, pd, tmp_path / "diff.nc")
    ds = read_grid(tmp_path / "diff.nc")
    np.testing.assert_allclose(ds["max_depth_difference"].values, 0.5)
    np.testing.assert_allclose(ds["max_speed_difference"].values, -1.0)
    np.testing.assert_allclose(ds["max_momentum_flux_difference"].values, -2.5)
    assert ds["max_momentum_flux_difference"].attrs["units"] == "m3 s-2"
    a = ds["arrival_time_difference"].values[0]
    assert a[0] == -1.0 and np.all(np.isnan(a[1:]))
    np.testing.assert_array_equal(ds["wet_change"].values[0], [0, -1, 1, 0])
    assert ds["arrival_time_difference"].attrs["units"] == "s"
    assert ds["max_speed_difference"].attrs["units"] == "m s-1"
    other = write_grid(tmp_path / "other.nc", GridSpec(X0, Y0, 1.0, 5, 3),
                       {k: np.zeros((3, 5)) for k in intact}, CRS, history="t")
    with pytest.raises(CCDError, match=r"other.nc: grid .* differs from the intact case's"):
        compare_cases(pi, other, tmp_path / "diff2.nc")


def test_products_schema_defaults(root):
    """The products section validates and fills its defaults (every key documented)."""
    import yaml
    from scripts.configuration import validate_config

    cfg = yaml.safe_load((root / "config" / "config.yaml").read_text())
    cfg["products"] = {}
    validate_config(cfg)
    p = cfg["products"]
    assert p["wet_threshold"] == 0.1 and p["bin_size"] is None and p["gauges"] == []
    assert p["arrival_interpolation"] == "linear" and p["building_ring_width"] == 2.0
    bad = dict(cfg, products={"wet_treshold": 0.2})
    with pytest.raises(CCDError, match="did you mean 'wet_threshold'"):
        validate_config(bad)


def test_building_table_carries_collapse_flag(tmp_path):
    """In the damaged case the layer has `collapsed`: the table copies it (a building of two parts
    is one row, collapsed when any part is) and the ring is that of the union of the parts."""
    from scripts.map_inundation import building_statistics, write_building_csv

    spec = GridSpec(X0, Y0, 1.0, 11, 11)
    parts = [box(1002.5, 2002.5, 1004.5, 2007.5), box(1004.5, 2002.5, 1007.5, 2004.5)]
    layer = BuildingLayer(parts, {"bid": np.array([7, 7]), "height": np.array([3.0, 5.0]),
                                  "collapsed": np.array([False, True])}, resolve_crs(CRS))
    depth = np.zeros((11, 11))
    depth[:, 1] = 1.5                     # water only along x = 1001 (in the ring of the left part)
    bid = np.full((11, 11), -1)
    rows = building_statistics(layer, spec, depth, depth, np.where(depth > 0, 3.0, np.nan), bid, 2.0,
                               depth ** 3)
    assert len(rows) == 1
    r = rows[0]
    assert (r["bid"], r["collapsed"], r["height_m"]) == (7, 1, 5.0)
    assert r["max_depth_m"] == 1.5 and r["arrival_time_s"] == 3.0
    # the union's ring: no vertex inside either part counts, e.g. (1005, 2003) of the second part
    import shapely
    ring = shapely.union_all(parts).buffer(2.0).difference(shapely.union_all(parts))
    X, Y = np.meshgrid(spec.x, spec.y)
    assert r["n_cells"] == int(shapely.contains_xy(ring, X, Y).sum())
    assert not shapely.contains_xy(ring, 1005.0, 2003.0)
    write_building_csv(tmp_path / "b.csv", rows)
    head = (tmp_path / "b.csv").read_text().splitlines()[0]
    assert head == ("bid,n_cells,max_depth_m,max_speed_m_s,arrival_time_s,height_m,"
                    "max_momentum_flux_m3_s2,collapsed")
