"""Arrow (ii), DEM -> CCD GRID elevation (scripts/build_elevation.py): bilinear interpolation,
reprojection from lat/lon, mosaics, the no-data policy, bad input and the Merewether default."""

import numpy as np
import pytest

from ccd.crs import transformer
from ccd.errors import CCDError
from ccd.grid import GridSpec, read_grid
from scripts.build_elevation import (bilinear, build_elevation, fill_nodata, group_tiles, mosaic,
                                     resample, sample)
from scripts.configuration import load_config
from scripts.dem_readers import DemRaster, read_dem
from test_dem_helpers import gsi_from_grid, gsi_xml, write_asc

GSI_TILE = "gis/gsi_fgd/FG-GML-5238-74-00-DEM5A-20161001.xml"
PLANE_CRS = "EPSG:6676"   # JGD2011 plane rectangular zone VIII (origin 138.5 E, 36 N): covers the tile


def plane(x, y):
    return 12.5 + 0.031 * (x - 1000.0) - 0.017 * (y - 2000.0)


def assert_no_leftovers(folder, name):
    assert not (folder / name).exists()
    assert not list(folder.glob(".*_tmp*")), list(folder.iterdir())


# ------------------------------------------------------------------------------------ bilinear
def test_bilinear_is_exact_on_a_plane():
    # Bilinear interpolation reproduces affine functions exactly; the only error is float round-off
    # (~1e-16 relative of values ~10-50 m, so 1e-10 m is generous and still catches any index slip).
    r = DemRaster(np.zeros((40, 50)), 1000.0, 2000.0, 5.0, 5.0, None, "plane")
    r.values = plane(*np.meshgrid(r.x, r.y))
    rng = np.random.default_rng(1)
    x = rng.uniform(1000.0, 1000.0 + 49 * 5.0, 5000)
    y = rng.uniform(2000.0, 2000.0 + 39 * 5.0, 5000)
    v, inside = sample(r, x, y)
    assert inside.all()
    np.testing.assert_allclose(v, plane(x, y), rtol=0, atol=1e-10)
    # a quadratic is NOT reproduced: the check has teeth (error h^2/8 * f'' = 25/8 * 2e-3 m at mid-cell)
    q = DemRaster(1e-3 * (np.meshgrid(r.x, r.y)[0] - 1000.0) ** 2, 1000.0, 2000.0, 5.0, 5.0, None, "quad")
    vq, _ = sample(q, np.array([1002.5]), np.array([2002.5]))
    assert vq[0] - 1e-3 * 2.5 ** 2 == pytest.approx(25 / 4 * 1e-3, rel=1e-9)


def test_bilinear_reproduces_the_source_at_its_points_even_beside_a_hole():
    rng = np.random.default_rng(2)
    vals = rng.normal(20.0, 5.0, (30, 20))
    vals[10, 7] = np.nan
    r = DemRaster(vals, 0.0, 0.0, 5.0, 5.0, None, "rough")
    X, Y = np.meshgrid(r.x, r.y)
    v, inside = sample(r, X, Y)
    assert inside.all()
    ok = ~np.isnan(vals)
    # on a lattice point three of the four weights are exactly 0 and the fourth is 1
    np.testing.assert_array_equal(v[ok], vals[ok])
    assert np.isnan(v[10, 7])
    # off the lattice, stencils touching the hole are no-data, never 0
    vm, _ = sample(r, np.array([7 * 5.0 + 1.0, 7 * 5.0 + 10.0]), np.array([10 * 5.0 + 1.0, 10 * 5.0 + 10.0]))
    assert np.isnan(vm[0]) and np.isfinite(vm[1])
    # beyond the last sample there is no extrapolation
    vo, io = bilinear(vals, np.array([-0.01, 19.0, 19.01]), np.array([3.0, 3.0, 3.0]))
    assert list(io) == [False, True, False] and np.isnan(vo[0]) and np.isnan(vo[2])


def test_plane_in_lonlat_is_exact_after_reprojection(tmp_path):
    # The contract: the CCD value at a vertex is the bilinear interpolant of the source samples in the
    # source's CRS, at the vertex's lon/lat (pyproj). For z linear in lon/lat that is z(lon, lat) exactly.
    ny, nx = 60, 90
    lon0, lat0 = 138.5, 35.25
    d = 0.2 / 3600
    lon = lon0 + d * (np.arange(nx) + 0.5)
    lat = lat0 + d * (np.arange(ny) + 0.5)

    def zf(lo, la):
        return 100.0 + 3.0e4 * (lo - lon0) - 2.0e4 * (la - lat0)

    LO, LA = np.meshgrid(lon, lat)
    grid = np.round(zf(LO, LA), 2)                    # what the file stores (2 decimals)
    f = tmp_path / "plane.xml"
    f.write_bytes(gsi_from_grid(grid[::-1], lat0, lon0, lat0 + ny * d, lon0 + nx * d))
    to_plane = transformer("EPSG:6668", PLANE_CRS)
    cx, cy = to_plane.transform(lon0 + nx * d / 2, lat0 + ny * d / 2)
    dom = dict(xmin=round(cx) - 40.0, ymin=round(cy) - 30.0, xmax=round(cx) + 40.0, ymax=round(cy) + 30.0)
    out = tmp_path / "elev.nc"
    s = build_elevation([{"path": str(f)}], out, crs=PLANE_CRS, domain=dom, resolution=1.0,
                        nodata={"policy": "fail"})
    assert s["missing"] == 0
    ds = read_grid(out, ["elevation"])
    X, Y = np.meshgrid(ds["x"].values, ds["y"].values)
    lo, la = transformer(PLANE_CRS, "EPSG:6668").transform(X, Y)
    # exact up to the file's 0.005 m rounding (a convex combination of rounded samples) and float32 storage
    err = ds["elevation"].values - zf(lo, la)
    assert np.abs(err).max() < 0.005 + 1e-4
    assert ds.attrs["crs"].to_epsg() == 6676
    # the check has teeth: sampling at the vertex's lon/lat shifted by a tenth of a cell is 10x off
    assert np.abs(zf(lo + d / 10, la) - zf(lo, la)).max() > 10 * (0.005 + 1e-4)


def test_real_gsi_tile_reprojected_equals_direct_bilinear(test_data, tmp_path):
    (t,) = read_dem(test_data / GSI_TILE)
    to_plane = transformer("EPSG:6668", PLANE_CRS)
    x0, y0 = to_plane.transform(138.503, 35.252)
    dom = dict(xmin=round(x0), ymin=round(y0), xmax=round(x0) + 300.0, ymax=round(y0) + 200.0)
    out = tmp_path / "gsi.nc"
    s = build_elevation([{"path": str(test_data / GSI_TILE)}], out, crs=PLANE_CRS, domain=dom)
    ds = read_grid(out, ["elevation"])
    e = ds["elevation"].values
    assert np.isfinite(e).all() and ds.attrs["dem_credit"].startswith("出典：国土地理院")
    rng = np.random.default_rng(3)
    back = transformer(PLANE_CRS, "EPSG:6668")
    filled = ds["elevation_filled"].values.astype(bool)
    checked = 0
    for _ in range(60):        # scalar textbook bilinear at the vertex's lon/lat
        j, i = rng.integers(0, e.shape[0]), rng.integers(0, e.shape[1])
        if filled[j, i]:
            continue
        lo, la = back.transform(ds["x"].values[i], ds["y"].values[j])
        fi, fj = (lo - t.x0) / t.dx, (la - t.y0) / t.dy
        i0, j0 = int(fi), int(fj)
        a, b = fi - i0, fj - j0
        v = t.values
        ref = ((1 - a) * (1 - b) * v[j0, i0] + a * (1 - b) * v[j0, i0 + 1]
               + (1 - a) * b * v[j0 + 1, i0] + a * b * v[j0 + 1, i0 + 1])
        assert e[j, i] == pytest.approx(ref, abs=2e-5)      # float32 storage of ~200-500 m values
        checked += 1
    assert checked > 40
    assert s["filled"] == int(filled.sum())


# ---------------------------------------------------------------------------- 5 m -> 1 m round trip
def test_round_trip_5m_to_1m_on_merewether(root):
    (m,) = read_dem(root / "data" / "merewether" / "topography1.zip", format="esri_ascii")
    v = m.values
    coarse = DemRaster(v[::5, ::5].copy(), m.x0, m.y0, 5 * m.dx, 5 * m.dy, m.crs, "5m")   # every 5th point
    X, Y = np.meshgrid(m.x, m.y)
    z, _ = sample(coarse, X, Y)
    ok = np.isfinite(z) & np.isfinite(v)
    err = z[ok] - v[ok]
    rms, worst = float(np.sqrt(np.mean(err ** 2))), float(np.abs(err).max())
    # nearest-neighbour from the same 5 m samples, for comparison
    ni = np.minimum(np.rint((X - coarse.x0) / coarse.dx).astype(int), coarse.nx - 1)
    nj = np.minimum(np.rint((Y - coarse.y0) / coarse.dy).astype(int), coarse.ny - 1)
    nn = coarse.values[nj, ni] - v
    rms_nn = float(np.sqrt(np.nanmean(nn[ok] ** 2)))
    print(f"Merewether 5 m -> 1 m bilinear round trip: RMS {rms:.4f} m, max {worst:.3f} m over "
          f"{ok.sum()} points (nearest neighbour: RMS {rms_nn:.4f} m)")
    # 1. the 5 m samples themselves come back exactly
    np.testing.assert_allclose(z[::5, ::5][ok[::5, ::5]], v[::5, ::5][ok[::5, ::5]], rtol=0, atol=1e-9)
    # 2. rigorous pointwise bound: the interpolant is a convex combination of its 5 m cell's corners,
    #    so it cannot leave the range [min, max] of the 1 m values of that cell (corners included)
    for j in range(0, v.shape[0] - 5, 5):
        for i in range(0, v.shape[1] - 5, 5):
            blk, zb = v[j:j + 6, i:i + 6], z[j:j + 6, i:i + 6]
            good = np.isfinite(zb) & np.isfinite(blk)
            if good.any():
                lo, hi = np.nanmin(blk), np.nanmax(blk)
                assert (zb[good] >= lo - 1e-9).all() and (zb[good] <= hi + 1e-9).all()
    # 3. RMS below 0.10 m: within the ~0.1-0.15 m (1 sigma) vertical accuracy of the airborne-LiDAR
    #    source DEM, i.e. the 5 m -> 1 m step adds no more error than the data has. The bound bites:
    #    a 1 m misregistration of the same data gives 0.149 m, nearest neighbour 0.25 m.
    assert rms < 0.10
    assert rms < 0.5 * rms_nn


# ------------------------------------------------------------------------------------------ mosaic
def _field(nx, ny, x0, y0, h):
    x, y = x0 + h * np.arange(nx), y0 + h * np.arange(ny)
    X, Y = np.meshgrid(x, y)
    return np.round(30 + 5 * np.sin(X / 37.0) * np.cos(Y / 23.0) + 0.01 * X, 3)   # south-up


def test_mosaic_of_two_adjacent_asc_tiles_equals_the_single_grid(tmp_path):
    h, xll, yll = 5.0, 1000.0, 2000.0
    full = _field(40, 30, xll + h / 2, yll + h / 2, h)          # values at cell centres
    write_asc(tmp_path / "full.asc", full[::-1], xll, yll, h)
    write_asc(tmp_path / "west.asc", full[:, :17][::-1], xll, yll, h)
    write_asc(tmp_path / "east.asc", full[:, 17:][::-1], xll + 17 * h, yll, h)   # shares the seam
    dom = dict(xmin=1003.0, ymin=2003.0, xmax=1190.0, ymax=2140.0)   # crosses the seam at x = 1085
    kw = dict(crs="EPSG:32654", domain=dom, resolution=1.0, nodata={"policy": "fail"})
    a = build_elevation([{"path": str(tmp_path / "full.asc"), "crs": "EPSG:32654"}], tmp_path / "a.nc", **kw)
    b = build_elevation([{"path": str(tmp_path / "[we]*.asc"), "crs": "EPSG:32654"}], tmp_path / "b.nc", **kw)
    assert (a["tiles"], b["tiles"], b["groups"]) == (1, 2, 1)
    ea = read_grid(tmp_path / "a.nc")["elevation"].values
    eb = read_grid(tmp_path / "b.nc")["elevation"].values
    np.testing.assert_array_equal(ea, eb)


def test_mosaic_of_the_real_gsi_tile_split_in_two_equals_the_tile(test_data, tmp_path):
    (t,) = read_dem(test_data / GSI_TILE)
    nw = t.north_up()
    mid = 35.25 + 1 / 240                                  # split the 150 rows into 75 + 75
    (tmp_path / "n.xml").write_bytes(gsi_from_grid(nw[:75], f"{mid:.9f}", 138.5, "35.258333333", 138.5125))
    (tmp_path / "s.xml").write_bytes(gsi_from_grid(nw[75:], 35.25, 138.5, f"{mid:.9f}", 138.5125))
    halves = read_dem(tmp_path / "n.xml") + read_dem(tmp_path / "s.xml")
    groups = group_tiles(halves)
    assert len(groups) == 1                                # the snapped corners put both on one lattice
    m = mosaic(groups[0])
    assert (m.x0, m.y0, m.dx, m.dy, m.nx, m.ny) == (t.x0, t.y0, t.dx, t.dy, t.nx, t.ny)  # bit for bit
    np.testing.assert_array_equal(m.values, t.values)     # NaN (inland water) in the same places
    to_plane = transformer("EPSG:6668", PLANE_CRS)
    x0, y0 = to_plane.transform(138.504, 35.2535)          # straddles the seam at 35.2541667
    dom = dict(xmin=round(x0), ymin=round(y0), xmax=round(x0) + 120.0, ymax=round(y0) + 150.0)
    spec = GridSpec.from_bounds(dom["xmin"], dom["ymin"], dom["xmax"], dom["ymax"], 1.0)
    e1, _, _ = resample([t], spec, PLANE_CRS)
    e2, _, _ = resample([m], spec, PLANE_CRS)
    np.testing.assert_array_equal(e1, e2)
    assert np.isfinite(e1).mean() > 0.9


def test_first_listed_source_wins_where_groups_overlap(tmp_path):
    h = 5.0
    coarse = np.full((20, 20), 10.0)
    fine = np.full((12, 12), 20.0)
    write_asc(tmp_path / "coarse.asc", coarse, 0.0, 0.0, 2 * h)
    write_asc(tmp_path / "fine.asc", fine, 50.0, 50.0, h)
    dom = dict(xmin=10.0, ymin=10.0, xmax=180.0, ymax=180.0)
    out = tmp_path / "e.nc"
    build_elevation([{"path": str(tmp_path / "fine.asc"), "crs": "EPSG:32654"},
                     {"path": str(tmp_path / "coarse.asc"), "crs": "EPSG:32654"}], out,
                    crs="EPSG:32654", domain=dom, nodata={"policy": "fail"})
    ds = read_grid(out)
    e = ds["elevation"].sel(x=80.0, y=80.0).item(), ds["elevation"].sel(x=150.0, y=150.0).item()
    assert e == (20.0, 10.0)


# ----------------------------------------------------------------------------------------- no-data
def test_fill_policies_nearest_idw_and_limits():
    spec = GridSpec(0.0, 0.0, 1.0, 30, 20)
    X, Y = np.meshgrid(spec.x, spec.y)
    base = 2.0 + 0.1 * X + 0.05 * Y
    e = base.copy()
    e[8:11, 12:15] = np.nan                              # a 3 x 3 hole
    f, filled, st = fill_nodata(e.copy(), spec, nodata={"method": "nearest", "max_distance": 5.0})
    assert st["filled"] == 9 and filled.sum() == 9 and not np.isnan(f).any()
    assert f[9, 12] == base[9, 11]                       # nearest valid vertex: one to the west
    assert f[8, 12] in (base[7, 12], base[8, 11])        # corner: two at 1 m, either is right
    g, _, _ = fill_nodata(e.copy(), spec, nodata={"method": "idw"})
    # IDW is a convex combination of the hole's rim: within the rim's range, close to the plane
    rim = base[7:12, 11:16]
    assert (g[8:11, 12:15] >= rim.min()).all() and (g[8:11, 12:15] <= rim.max()).all()
    assert np.abs(g[8:11, 12:15] - base[8:11, 12:15]).max() < 0.15
    np.testing.assert_array_equal(g[~np.isnan(e)], base[~np.isnan(e)])   # valid vertices untouched
    with pytest.raises(CCDError, match=r"tile.asc.*9 of 600 grid vertices.*dem.nodata.policy: fill"):
        fill_nodata(e.copy(), spec, nodata={"policy": "fail"}, files=["tile.asc"])
    with pytest.raises(CCDError, match=r"tile.asc.*farther than dem.nodata.max_distance = 1.0 m"):
        fill_nodata(e.copy(), spec, nodata={"max_distance": 1.0}, files=["tile.asc"])


def test_vertices_outside_every_tile_are_nodata(tmp_path):
    f = write_asc(tmp_path / "t.asc", _field(20, 20, 2.5, 2.5, 5.0)[::-1], 0.0, 0.0, 5.0)
    src = [{"path": str(f), "crs": "EPSG:32654"}]
    dom = dict(xmin=0.0, ymin=0.0, xmax=120.0, ymax=90.0)   # centres span 2.5..97.5: 22.5 m beyond in x
    with pytest.raises(CCDError, match=r"t.asc.*0 on DEM no-data, \d+ outside every tile"):
        build_elevation(src, tmp_path / "o.nc", crs="EPSG:32654", domain=dom, nodata={"policy": "fail"})
    assert_no_leftovers(tmp_path, "o.nc")
    with pytest.raises(CCDError, match=r"max_distance = 10.0 m"):
        build_elevation(src, tmp_path / "o.nc", crs="EPSG:32654", domain=dom, nodata={"max_distance": 10.0})
    assert_no_leftovers(tmp_path, "o.nc")
    s = build_elevation(src, tmp_path / "o.nc", crs="EPSG:32654", domain=dom, nodata={"max_distance": 25.0})
    ds = read_grid(tmp_path / "o.nc")
    fl = ds["elevation_filled"].values.astype(bool)
    assert s["outside"] == s["filled"] == fl.sum() > 0
    assert fl[:, ds["x"].values > 97.5].all() and not fl[3:-3, 3:15].any()


def test_gsi_sea_level_reaches_the_grid(tmp_path):
    # A coastal tile: the eastern half is 海水面 (sea surface, -9999. in the file) -> dem.sea_level.
    ny, nx, d = 30, 40, 0.2 / 3600
    tuples = [("海水面", "-9999.") if i >= 20 else ("地表面", "3.00") for j in range(ny) for i in range(nx)]
    f = tmp_path / "coast.xml"
    f.write_bytes(gsi_xml(tuples, nx, ny, 35.25, 138.5, 35.25 + ny * d, 138.5 + nx * d))
    to_plane = transformer("EPSG:6668", PLANE_CRS)
    x0, y0 = to_plane.transform(138.5 + 5 * d, 35.25 + 5 * d)
    dom = dict(xmin=round(x0), ymin=round(y0), xmax=round(x0) + 150.0, ymax=round(y0) + 80.0)
    out = tmp_path / "coast.nc"
    build_elevation([{"path": str(f)}], out, crs=PLANE_CRS, domain=dom, sea_level=-0.4,
                    nodata={"policy": "fail"})
    e = read_grid(out)["elevation"].values
    assert e[:, 0].max() == pytest.approx(3.0) and e[:, -1].min() == pytest.approx(-0.4)
    with pytest.raises(CCDError, match="coast.xml.*on DEM no-data"):   # sea kept as no-data
        build_elevation([{"path": str(f)}], out, crs=PLANE_CRS, domain=dom, sea_level=None,
                        nodata={"policy": "fail"})


# -------------------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("case", ["empty", "all_nodata", "unknown_format", "no_overlap"])
def test_bad_input_names_the_file_and_leaves_no_output(tmp_path, case):
    out = tmp_path / "out" / "elevation.nc"
    dom = dict(xmin=0.0, ymin=0.0, xmax=20.0, ymax=20.0)
    if case == "empty":
        f = tmp_path / "empty.asc"
        f.write_text("")
        pattern = r"empty.asc.*empty"
    elif case == "all_nodata":
        f = write_asc(tmp_path / "nodata.asc", np.full((6, 6), np.nan), 0.0, 0.0, 5.0)
        pattern = r"nodata.asc.*no valid elevation"
    elif case == "unknown_format":
        f = tmp_path / "dem.bil"
        f.write_bytes(b"\x00" * 64)
        pattern = r"dem.bil.*unknown DEM file format"
    else:
        f = write_asc(tmp_path / "far.asc", np.ones((6, 6)), 5000.0, 5000.0, 5.0)
        pattern = r"far.asc.*no DEM tile overlaps the domain"
    with pytest.raises(CCDError, match=pattern):
        build_elevation([{"path": str(f), "crs": "EPSG:32654"}], out, crs="EPSG:32654", domain=dom)
    assert not out.parent.exists() or not list(out.parent.iterdir())


def test_geographic_scenario_crs_is_rejected(tmp_path, test_data):
    with pytest.raises(CCDError, match="not projected"):
        build_elevation([{"path": str(test_data / GSI_TILE)}], tmp_path / "e.nc", crs="EPSG:6668",
                        domain=dict(xmin=138.5, ymin=35.25, xmax=138.51, ymax=35.255))


# ------------------------------------------------------------------------------ default scenario
def test_merewether_default_config(root, tmp_path):
    cfg = load_config(root / "config" / "config.yaml")
    dem = cfg["dem"]
    src = [{**s, "path": str(root / s["path"])} for s in dem["sources"]]
    out = tmp_path / "elevation.nc"
    s = build_elevation(src, out, crs=cfg["crs"], domain=cfg["domain"], resolution=dem["resolution"],
                        sea_level=dem["sea_level"], nodata=dem["nodata"], history="test")
    ds = read_grid(out, ["elevation", "elevation_filled"])
    e = ds["elevation"].values
    d = cfg["domain"]
    assert e.shape == (int(d["ymax"] - d["ymin"]) + 1, int(d["xmax"] - d["xmin"]) + 1)
    assert ds.attrs["grid_spec"].dx == 1.0
    assert np.isfinite(e).all() and ds["elevation"].dtype == np.float32
    (m,) = read_dem(root / "data" / "merewether" / "topography1.zip", format="esri_ascii")
    assert np.nanmin(m.values) - 1e-3 <= e.min() and e.max() <= np.nanmax(m.values) + 1e-3
    # the default domain lies inside the DEM's cell centres, so only vertices whose bilinear stencil
    # touches one of the DEM's 73 no-data cells (41 at the north of its west column, 32 at the east of
    # its south row) are filled
    fl = ds["elevation_filled"].values.astype(bool)
    assert s["filled"] == fl.sum() < 0.01 * fl.size
    X, Y = np.meshgrid(ds["x"].values, ds["y"].values)
    np.testing.assert_array_equal(fl, np.isnan(sample(m, X, Y)[0]))
    assert s["max_fill_distance"] <= 2.0
    # away from the fill, the 1 m grid matches the (0.99994 m) source at its nearly coincident points
    assert abs(float(ds["elevation"].sel(x=382400.0, y=6354500.0)) -
               float(sample(m, np.array([382400.0]), np.array([6354500.0]))[0][0])) < 1e-4
