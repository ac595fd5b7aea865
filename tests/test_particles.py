"""Arrow (vi): particles from the CCD GRID -- analytic counts, closed walls, no fluid in solids,
fluid mass, hydrostatic density, bad input."""

import csv
import math

import numpy as np
import pytest
import shapely
from scipy import ndimage
from shapely import affinity
from shapely.geometry import Polygon, box

from ccd import CCDError, GridSpec, write_grid
from scripts.build_particles import (Settings, build_particles, close_diagonal_gaps,
                                     generate_particles, make_lattice, sample_grid)
from scripts.rasterise_buildings import rasterise_polygons
from solvers.sph.particle_file import read_particle_file

L = 3   # ceil(2 h / dx) for h = 1.3 dx


def settings(**kw):
    cfg = {"particle_spacing": 1.0, "water": {"height": 4.0}, "trim": {"rule": "none"},
           "input_region": {"box": {"xmin": -0.5, "ymin": -0.5, "xmax": 5.5, "ymax": 30.5}},
           "initial_velocity": [0.5, 0.0, 0.0]}
    cfg.update(kw)
    return Settings.from_config(cfg)


def counts_of(c, part):
    return c[("boundary", part)] if part != "fluid" else c[("fluid", "all")]


# -- analytic counts --------------------------------------------------------------------------------

@pytest.mark.parametrize("ground", [0.0, 5.3, -2.0])
def test_flat_ground_has_exactly_L_layers_and_the_block_its_lattice_count(ground):
    spec = GridSpec(100.0, 200.0, 1.0, 41, 31)
    e = np.full((31, 41), ground)
    st = settings(input_region={"box": {"xmin": 99.5, "ymin": 199.5, "xmax": 105.5, "ymax": 230.5}})
    a, at, c, _ = generate_particles(spec, e, np.zeros_like(e), st)
    assert at["boundary_layers"] == L == math.ceil(2 * 1.3)
    assert counts_of(c, "ground") == L * 41 * 31 and c[("boundary", "all")] == L * 41 * 31
    assert counts_of(c, "fluid") == 6 * 31 * 4            # 6 x 31 columns, 4 m = 4 levels of 1 m
    b = a["kind"] == 1
    top = math.floor(ground + 1e-9)                      # lattice levels are tied to z = k dx
    assert np.all(np.isin(a["z"][b], [top, top - 1, top - 2]))
    assert a["z"][~b].min() == top + 1


def test_coarser_lattice_counts_and_samples_grid_vertices():
    spec = GridSpec(0.0, 0.0, 1.0, 41, 31)
    yy, xx = np.mgrid[0:31, 0:41]
    e = 0.05 * xx + 0.02 * yy
    st = settings(particle_spacing=2.0, input_region={"side": "west", "width": 8.0}, water={"height": 6.0})
    lat = make_lattice(spec, 2.0)
    assert (lat.nx, lat.ny, lat.s) == (21, 16, 2.0)
    ground, _ = sample_grid(lat, spec, e, np.zeros_like(e))
    np.testing.assert_array_equal(ground, e[::2, ::2])
    a, at, c, _ = generate_particles(spec, e, np.zeros_like(e), st)
    assert at["dx"] == 2.0 and at["h"] == pytest.approx(2.6)
    assert c[("boundary", "all")] >= L * 21 * 16 and counts_of(c, "fluid") > 0
    # A finer lattice interpolates bilinearly (exact for a plane) and takes the cell's building.
    fine = make_lattice(spec, 0.5)
    g, bh = sample_grid(fine, spec, e, np.where(xx == 10, 7.0, 0.0))
    np.testing.assert_allclose(g, 0.05 * fine.x[None, :] + 0.02 * fine.y[:, None], atol=1e-12)
    # cell of vertex 10 spans [9.5, 10.5): lattice x 9.5 and 10.0 in it, 10.5 goes east (half-open).
    assert set(fine.x[bh[0] > 0]) == {9.5, 10.0}


def test_box_building_matches_the_analytic_count_by_part():
    spec = GridSpec(0.0, 0.0, 1.0, 41, 31)
    e = np.zeros((31, 41))
    bh = np.zeros_like(e)
    a_, b_, nh = 10, 12, 6
    bh[10:10 + a_, 12:12 + b_] = nh * 1.0                 # a x b columns, 6 m = 6 levels
    a, at, c, info = generate_particles(spec, e, bh, settings())
    n = 41 * 31
    inner = (a_ - 2 * L) * (b_ - 2 * L)
    # ground L everywhere except under the interior; walls: full columns on the L-wide rim;
    # roof: L layers over the interior.
    assert c[("boundary", "ground")] == L * (n - inner)
    assert c[("boundary", "wall")] == nh * (a_ * b_ - inner)
    assert c[("boundary", "roof")] == L * inner
    assert c[("boundary", "all")] == L * n + nh * (a_ * b_ - inner)
    assert info["closed_corners"] == 0


def test_side_wall_and_head_trim_counts():
    spec = GridSpec(0.0, 0.0, 1.0, 21, 11)
    e = np.zeros((11, 21))
    e[:, 15:] = 60.0                                        # a plateau far above any water
    st = settings(side_walls=["west"], trim={"rule": "head", "head_factor": 3.0},
                  water={"height": 4.0}, input_region={"side": "west", "width": 5.0},
                  initial_velocity=[0.0, 0.0, 0.0])
    a, at, c, info = generate_particles(spec, e, np.zeros_like(e), st)
    z_head = 4.0 + 3.0 * 4.0                               # eta_max + 3 (D + 0)
    assert at["head_level"] == pytest.approx(z_head)
    k_head = math.floor(z_head)
    # The west wall: L columns x 11 rows, from L-1 below the ground to the head level.
    assert c[("boundary", "side_wall")] == L * 11 * (k_head - (0 - L + 1) + 1)
    b = a["kind"] == 1
    assert a["z"][b].max() == k_head                       # nothing above the head level
    assert not np.any(b & (a["x"] >= 15) & (a["z"] > 40))  # the plateau's top is trimmed
    assert info["trimmed"] > 0


# -- fluid: mass, density, placement ----------------------------------------------------------------

def test_fluid_mass_is_density_times_region_volume():
    spec = GridSpec(0.0, 0.0, 1.0, 61, 51)
    e = np.full((51, 61), 2.0)
    # Region box on half-lattice lines: the lattice count is exact.
    st = settings(input_region={"box": {"xmin": 3.5, "ymin": 4.5, "xmax": 23.5, "ymax": 40.5}},
                  water={"height": 6.0})
    a, at, c, _ = generate_particles(spec, e, np.zeros_like(e), st)
    f = a["kind"] == 0
    assert a["mass"][f].sum() == pytest.approx(1000.0 * 20 * 36 * 6.0, rel=1e-12)
    # A rotated polygon: the lattice area is within one lattice row of perimeter of the area.
    poly = affinity.rotate(box(15, 10, 45, 35), 27.0)
    st = settings(input_region={"polygon": [list(p) for p in poly.exterior.coords[:-1]]},
                  water={"height": 6.0})
    a, at, c, _ = generate_particles(spec, e, np.zeros_like(e), st)
    f = a["kind"] == 0
    assert abs(a["mass"][f].sum() - 1000.0 * poly.area * 6.0) <= 1000.0 * 6.0 * poly.length * 1.0
    assert np.all(a["mass"][f] == 1000.0)


def test_hydrostatic_density_and_speed_of_sound():
    spec = GridSpec(0.0, 0.0, 1.0, 21, 21)
    e = np.zeros((21, 21))
    st = settings(water={"height": 12.0}, initial_velocity=[5.0, 0.0, 0.0],
                  input_region={"side": "west", "width": 5.0})
    a, at, c, _ = generate_particles(spec, e, np.zeros_like(e), st)
    g, rho0 = 9.81, 1000.0
    f = a["kind"] == 0
    # 10 x the fastest the water can get: 5 m/s plus the fall from the top fluid particle to the
    # lowest (boundary) particle, at least the 12 m column below its surface
    fall = a["z"][f].max() - a["z"].min()
    assert fall >= 12.0 - 1.0
    c0 = 10 * math.sqrt(5.0 ** 2 + 2 * g * fall)
    assert at["c0"] == pytest.approx(c0, rel=1e-12)
    # Tait's equation of state inverted at the hydrostatic pressure p = rho0 g (12 - z):
    # p = c0^2 rho0 / 7 ((rho / rho0)^7 - 1).
    p = rho0 * g * (12.0 - a["z"][f])
    rho = a["rho"][f]
    np.testing.assert_allclose(c0 ** 2 * rho0 / 7 * ((rho / rho0) ** 7 - 1), p, rtol=1e-9, atol=1e-6)
    assert rho.max() / rho0 - 1 < 0.01                    # weakly compressible: < 1 % at c0 = 10 v
    assert np.all(a["vx"][f] == 5.0) and np.all(a["vx"][~f] == 0.0)
    assert np.all(a["rho"][~f] == rho0)


def test_no_fluid_inside_buildings_or_below_the_ground():
    rng = np.random.default_rng(3)
    spec = GridSpec(0.0, 0.0, 1.0, 61, 61)
    yy, xx = np.mgrid[0:61, 0:61]
    e = 3 + 2 * np.sin(xx / 9.0) * np.cos(yy / 7.0) + 0.3 * rng.standard_normal((61, 61))
    polys = [affinity.rotate(box(cx - w, cy - d, cx + w, cy + d), rng.uniform(0, 90))
             for cx, cy, w, d in rng.uniform([5, 5, 1, 1], [55, 55, 6, 4], (25, 4))]
    heights = rng.uniform(2, 15, len(polys))
    idx, _ = rasterise_polygons(polys, spec.x, spec.y)
    bh = np.where(idx >= 0, heights[np.maximum(idx, 0)], 0.0)
    st = settings(water={"level": 14.0, "height": None},
                  input_region={"box": {"xmin": -1, "ymin": -1, "xmax": 70, "ymax": 70}})
    a, at, c, _ = generate_particles(spec, e, bh, st)
    f = a["kind"] == 0
    i = np.rint(a["x"][f]).astype(int)
    j = np.rint(a["y"][f]).astype(int)
    z = a["z"][f]
    assert c[("fluid", "all")] > 10_000
    assert np.all(z > e[j, i])                             # above the ground of its column
    assert np.all(z > e[j, i] + bh[j, i])                  # and above any roof: never in a building
    assert np.all(z <= 14.0 + 1e-9)
    for poly, h in zip(polys, heights):                    # independently, against the footprints
        inside = shapely.contains_xy(poly, a["x"][f], a["y"][f])
        assert not np.any(inside & (z < e[j, i] + h - 1e-9) & (idx[j, i] >= 0) & (bh[j, i] >= h))
    # every fluid particle sits exactly one lattice step above a boundary particle or higher fluid
    b = ~f
    bkeys = set(zip(np.rint(a["x"][b]).astype(int), np.rint(a["y"][b]).astype(int), np.rint(a["z"][b]).astype(int)))
    lowest = {}
    for ii, jj, zz in zip(i, j, np.rint(z).astype(int)):
        lowest[(ii, jj)] = min(lowest.get((ii, jj), 10 ** 9), zz)
    assert all((ii, jj, zz - 1) in bkeys for (ii, jj), zz in lowest.items())


# -- closed walls -----------------------------------------------------------------------------------

def solid_model(info, nz_pad=4):
    """Dense solid / boundary arrays [k, j, i] on the lattice from the generator's column tops."""
    K = info["K"]
    k_lo, k_hi = int(K.min()) - L - nz_pad, int(K.max()) + nz_pad
    ks = np.arange(k_lo, k_hi + 1)
    solid = ks[:, None, None] <= K[None, :, :]
    return ks, solid


def boundary_mask(a, ks, shape, s=1.0, x0=0.0, y0=0.0):
    b = a["kind"] == 1
    m = np.zeros((ks.size,) + shape, bool)
    i = np.rint((a["x"][b] - x0) / s).astype(int)
    j = np.rint((a["y"][b] - y0) / s).astype(int)
    k = np.rint(a["z"][b] / s).astype(int) - ks[0]
    ok = (i >= 0) & (i < shape[1]) & (j >= 0) & (j < shape[0])
    m[k[ok], j[ok], i[ok]] = True
    return m


def kernel_support_covered(a, info, h=1.3):
    """Every solid lattice point within the kernel support 2h (Euclidean) of a non-solid lattice
    point is a boundary particle -- checked by a distance transform, independent of the generator's
    Chebyshev-interval construction."""
    ks, solid = solid_model(info)
    dist = ndimage.distance_transform_edt(solid)          # distance of solid points to non-solid
    need = solid & (dist <= 2 * h + 1e-9)
    have = boundary_mask(a, ks, solid.shape[1:])
    return int((need & ~have).sum()), int(need.sum())


def thin_diagonal_wall(spec, width=0.9):
    """A wall 0.9 m thick at 45 degrees across the whole domain: its raster is a chain of cells
    touching only at corners."""
    return affinity.rotate(box(-20, 30 - width / 2, 80, 30 + width / 2), 45, origin=(30, 30))


def sides_connected(K_cols, level, spec):
    """Are the two sides of the diagonal wall connected through non-solid lattice points at or
    below ``level`` (26-connectivity: a particle can move diagonally)?"""
    ks = np.arange(int(K_cols.min()) - 1, level + 1)
    free = ks[:, None, None] > K_cols[None, :, :]
    lab, _ = ndimage.label(free, structure=np.ones((3, 3, 3)))
    X, Y = np.meshgrid(spec.x, spec.y)
    above = lab[-1][(Y > X + 3) & free[-1]]
    below = lab[-1][(Y < X - 3) & free[-1]]
    return bool(set(above.ravel()) & set(below.ravel()))


def test_thin_diagonal_wall_is_closed():
    spec = GridSpec(0.0, 0.0, 1.0, 61, 61)
    e = np.zeros((61, 61))
    wall = thin_diagonal_wall(spec)
    idx, _ = rasterise_polygons([wall], spec.x, spec.y)
    bh = np.where(idx == 0, 8.0, 0.0)
    # The raw raster leaks: the two sides touch diagonally between the wall's cells.
    K_raw = np.floor(bh + 1e-6).astype(np.int64)
    assert sides_connected(K_raw, 7, spec)
    a, at, c, info = generate_particles(spec, e, bh, settings(
        input_region={"box": {"xmin": 30, "ymin": -1, "xmax": 61, "ymax": 20}}))
    assert info["closed_corners"] > 40
    assert not sides_connected(info["K"], 7, spec)          # closed below the wall's top (8 m)
    missing, need = kernel_support_covered(a, info)
    assert missing == 0 and need > 0
    # the closure only adds solid (never removes a building cell)
    assert np.all(info["K"] >= K_raw)


def lattice_layers_behind(a, info, depth=L):
    """For every non-solid lattice point next to a solid one along an axis, the next ``L`` points
    into the solid are boundary particles (as far as the solid extends -- a 45-degree building's
    tip is one cell wide -- and the lattice goes)."""
    ks, solid = solid_model(info)
    have = boundary_mask(a, ks, solid.shape[1:])
    free = ~solid
    bad = 0
    checked = 0
    for axis in range(3):
        for sign in (1, -1):
            for m in range(1, depth + 1):
                # point q free, q + d solid; require q + m d boundary if q + m d is solid
                q_free = free
                shifted_solid = np.roll(solid, -sign, axis=axis)
                target_have = np.roll(have, -sign * m, axis=axis)
                target_solid = np.roll(solid, -sign * m, axis=axis)
                valid = np.ones_like(solid)
                sl = [slice(None)] * 3
                n = solid.shape[axis]
                # discard wrapped-around points
                if sign > 0:
                    sl[axis] = slice(n - m, n)
                else:
                    sl[axis] = slice(0, m)
                valid[tuple(sl)] = False
                sel = q_free & shifted_solid & valid
                checked += int((sel & target_solid).sum())
                bad += int((sel & target_solid & ~target_have).sum())
    return bad, checked


def test_l_shaped_and_thick_diagonal_buildings_have_L_layers_behind_every_face():
    spec = GridSpec(0.0, 0.0, 1.0, 71, 61)
    e = np.zeros((61, 71))
    ell = Polygon([(8.3, 8.2), (40.6, 8.2), (40.6, 18.4), (18.7, 18.4), (18.7, 45.5), (8.3, 45.5)])
    diag = affinity.rotate(box(35, 32, 65, 40), 45, origin=(50, 36))   # 8 m thick at 45 degrees
    annex = box(18.7, 25.2, 30.4, 36.6)      # a lower building against the L: a wall between them
    idx, _ = rasterise_polygons([ell, diag, annex], spec.x, spec.y)
    bh = np.where(idx == 0, 7.0, np.where(idx == 1, 11.0, np.where(idx == 2, 3.0, 0.0)))
    a, at, c, info = generate_particles(spec, e, bh, settings(
        input_region={"box": {"xmin": 45, "ymin": -1, "xmax": 75, "ymax": 15}}))
    bad, checked = lattice_layers_behind(a, info)
    assert checked > 1000 and bad == 0
    missing, need = kernel_support_covered(a, info)
    assert missing == 0 and need > 0
    # the L's face towards the annex is a wall from below the annex's roof up to the L's roof
    b = a["kind"] == 1
    face = b & (a["x"] == 18.0) & (a["y"] == 30.0)
    assert set(a["z"][face]) >= set(np.arange(3.0 - L + 1, 7.0 + 1))
    # the interior ground of the thick buildings is not needed and left out
    assert c[("boundary", "ground")] < L * 71 * 61


def test_closure_kernel_on_a_checkerboard():
    K = np.array([[5, 0], [0, 5]], np.int64)
    bld = K > 0
    assert close_diagonal_gaps(K, bld) == 1
    assert (K >= 5).sum() == 3 and bld.sum() == 3
    K = np.array([[5, 0], [0, 0]], np.int64)                 # a lone corner: nothing to close
    assert close_diagonal_gaps(K, K > 0) == 0


# -- bad input --------------------------------------------------------------------------------------

def test_bad_input_is_a_clear_error():
    spec = GridSpec(0.0, 0.0, 1.0, 21, 21)
    e = np.full((21, 21), 10.0)
    z = np.zeros_like(e)
    with pytest.raises(CCDError, match="outside the domain"):
        generate_particles(spec, e, z, settings(
            input_region={"box": {"xmin": 500, "ymin": 500, "xmax": 600, "ymax": 600}}))
    with pytest.raises(CCDError, match="below the ground"):
        generate_particles(spec, e, z, settings(water={"level": 5.0, "height": None}))
    with pytest.raises(CCDError, match="not an integer multiple or fraction of the grid spacing 1.0"):
        generate_particles(spec, e, z, settings(particle_spacing=1.5))
    with pytest.raises(CCDError, match="exactly one of height and level"):
        settings(water={"level": 5.0, "height": 3.0})
    with pytest.raises(CCDError, match="exactly one of box, polygon, side"):
        settings(input_region={"side": "west", "box": {"xmin": 0, "ymin": 0, "xmax": 1, "ymax": 1}})
    with pytest.raises(CCDError, match="not a valid simple polygon"):
        generate_particles(spec, e, z, settings(input_region={"polygon": [[0, 0], [5, 5], [5, 0], [0, 5]]}))
    bad = e.copy()
    bad[3, 4] = np.nan
    with pytest.raises(CCDError, match="row 3, column 4"):
        generate_particles(spec, bad, z, settings())


# -- the rule function end to end on files -----------------------------------------------------------

def test_rule_writes_particle_file_and_counts(tmp_path):
    spec = GridSpec(382250.0, 6354265.0, 1.0, 31, 21)
    e = np.full((21, 31), 17.0, np.float32)
    bh = np.zeros_like(e)
    bh[5:12, 14:22] = 6.0
    write_grid(tmp_path / "elevation.nc", spec, {"elevation": e}, "EPSG:32756", history="elev")
    write_grid(tmp_path / "b.nc", spec, {"building_height": bh, "building_id": np.where(bh > 0, 1, -1),
                                         "surface": e + bh}, "EPSG:32756", history="raster")
    cfg = {"particle_spacing": 1.0, "water": {"height": 3.0, "level": None},
           "input_region": {"side": "west", "width": 6.0, "box": None, "polygon": None},
           "initial_velocity": [5.0, 0.0, 0.0], "side_walls": ["west"], "trim": {"rule": "head", "head_factor": 3.0}}
    counts, attrs = build_particles(tmp_path / "b.nc", tmp_path / "elevation.nc", tmp_path / "p.nc",
                                    tmp_path / "counts.csv", cfg, case="intact")
    arrays, at = read_particle_file(tmp_path / "p.nc")
    assert at["boundary_method"] == "dynamic" and int(at["boundary_layers"]) == L and int(at["dim"]) == 3
    assert int((arrays["kind"] == 0).sum()) == counts[("fluid", "all")] == 6 * 21 * 3
    assert np.all(arrays["x"] >= at["domain_min"][0]) and np.all(arrays["z"] <= at["domain_max"][2])
    rows = list(csv.DictReader(open(tmp_path / "counts.csv")))
    got = {(r["kind"], r["part"]): int(r["count"]) for r in rows}
    assert got[("fluid", "all")] == counts[("fluid", "all")]
    assert got[("all", "all")] == arrays["x"].size
    assert sum(got[("boundary", p)] for p in ("ground", "wall", "roof", "side_wall")) == got[("boundary", "all")]
    assert "raster" in at["history"] and "build_particles" in at["history"]


def test_pictures_render_off_screen(tmp_path):
    import imageio.v3 as iio
    from scripts.render_tsunami_setup import render_tsunami_setup

    spec = GridSpec(382250.0, 6354265.0, 1.0, 41, 31)
    e = np.tile(np.linspace(0, 4, 41), (31, 1)).astype(np.float32)
    bh = np.zeros_like(e)
    bh[10:18, 20:30] = 6.0
    write_grid(tmp_path / "elevation.nc", spec, {"elevation": e}, "EPSG:32756", history="elev")
    write_grid(tmp_path / "b.nc", spec, {"building_height": bh, "building_id": np.where(bh > 0, 1, -1),
                                         "surface": e + bh}, "EPSG:32756", history="raster")
    cfg = {"input_region": {"side": "west", "width": 10.0}, "water": {"height": 5.0}}
    build_particles(tmp_path / "b.nc", tmp_path / "elevation.nc", tmp_path / "p.nc", tmp_path / "c.csv", cfg)
    render_tsunami_setup(tmp_path / "elevation.nc", tmp_path / "b.nc", tmp_path / "p.nc",
                         tmp_path / "domain.png", tmp_path / "particles.png")
    for name in ("domain.png", "particles.png"):
        img = iio.imread(tmp_path / name)[..., :3].astype(int)
        assert img.shape[0] > 500
        blue = (img[..., 2] > 150) & (img[..., 0] < 120) & (img[..., 1] < 160)
        assert blue.sum() > 1000, name          # the input tsunami shows in blue
