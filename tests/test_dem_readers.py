"""DEM readers (scripts/dem_readers): real GSI DEM5A and Merewether ESRI ASCII tiles, synthetic
GeoTIFF / netCDF / GSI variants (short lists, startPoint, sea, no-data, Shift_JIS, zips), the
registry, and bad input (empty, all no-data, unknown format)."""

import zipfile

import numpy as np
import pytest
import xarray as xr

from ccd.errors import CCDError
from ccd.grid import GridSpec, write_grid
from scripts.dem_readers import DemRaster, read_dem, reader_for, readers, register, unregister
from test_dem_helpers import gsi_xml, write_asc

GSI_TILE = "gis/gsi_fgd/FG-GML-5238-74-00-DEM5A-20161001.xml"
MEREWETHER = "merewether/topography1.zip"


# ------------------------------------------------------------------------------------- GSI DEM5A
def test_gsi_dem5a_real_tile_shape_extent_and_values(test_data):
    (t,) = read_dem(test_data / GSI_TILE)
    assert t.values.shape == (150, 225)                       # 150 rows (lat) x 225 columns (lon)
    assert t.crs.to_epsg() == 6668                            # fguuid:jgd2011.bl
    lon0, lat0, lon1, lat1 = t.footprint
    assert lon0 == pytest.approx(138.5, abs=1e-12) and lon1 == pytest.approx(138.5125, abs=1e-12)
    assert lat0 == pytest.approx(35.25, abs=1e-12) and lat1 == pytest.approx(35.258333333, abs=1e-9)
    # the printed corner "35.258333333" (3e-10 deg short) is snapped to the 30" mesh edge
    assert abs(t.meta["envelope_latlon"][2] - (35.25 + 1 / 120)) < 1e-13
    assert t.dx == pytest.approx(0.2 / 3600) and t.dy == pytest.approx(0.2 / 3600)
    # cell-centre convention: the first value sits half a cell inside the NW corner
    assert t.x[0] == pytest.approx(138.5 + 0.1 / 3600) and t.y[-1] == pytest.approx(lat1 - 0.1 / 3600)
    nw = t.north_up()                                        # row 0 = the file's first (northern) row
    # values read by hand from the tupleList (line = tuple number):
    assert nw[0, 0] == 145.30            # tuple 1      "地表面,145.30"
    assert nw[0, 1] == 145.10            # tuple 2      "地表面,145.10"
    assert nw[0, 224] == 561.74          # tuple 225    "地表面,561.74" (end of the first row)
    assert nw[1, 0] == 145.00            # tuple 226    "地表面,145.00" (x fastest, rows north to south)
    assert np.isnan(nw[1, 1])            # tuple 227    "内水面,-9999." (inland water: no-data)
    assert nw[75, 0] == 251.06           # tuple 16876  "地表面,251.06"
    assert nw[149, 224] == 261.59        # tuple 33750  "地表面,261.59" (SE corner)
    assert t.values[0, 224] == 261.59    # ... which is row 0 of the ascending (south-up) array
    assert t.meta["types"] == {"地表面": 33448, "内水面": 302}
    assert int(np.isnan(t.values).sum()) == 302
    assert t.meta["mesh"] == "52387400" and "国土地理院" in t.meta["credit"]


def test_gsi_short_list_start_point_sea_and_nodata(tmp_path):
    # 4 x 3 grid, first value at column 1 of the first (northern) row, 7 tuples: the tail is missing.
    tuples = [("地表面", "10.0"), ("海水面", "-9999."), ("データなし", "12.0"), ("内水面", "-9999."),
              ("地表面", "14.5"), ("表層面", "15.0"), ("地表面", "-9999.")]
    f = tmp_path / "short.xml"
    f.write_bytes(gsi_xml(tuples, 4, 3, 35.0, 139.0, 35.0 + 3 / 4800, 139.0 + 4 / 4800, start=(1, 0)))
    (t,) = read_dem(f, sea_level=0.75)
    nw = t.north_up()
    expect = np.array([[np.nan, 10.0, 0.75, np.nan],     # 海水面 -> sea_level; データなし -> NaN even with a value
                       [np.nan, 14.5, 15.0, np.nan],     # 内水面 -9999. and 地表面 -9999. -> NaN
                       [np.nan, np.nan, np.nan, np.nan]])  # short list: tail is no-data
    np.testing.assert_array_equal(nw, expect)
    assert t.meta["sea_points"] == 1 and t.meta["tuples"] == 7
    (t2,) = read_dem(f, sea_level=None)                  # sea kept as no-data
    assert np.isnan(t2.north_up()[0, 2])


def test_gsi_order_shift_jis_and_zip_of_tiles(tmp_path):
    tuples = [("地表面", f"{v}.0") for v in range(6)]
    # +x+y: rows south to north
    f = tmp_path / "sjis.xml"
    f.write_bytes(gsi_xml(tuples, 3, 2, 35.0, 139.0, 35.0 + 2 / 4800, 139.0 + 3 / 4800,
                          order="+x+y", encoding="Shift_JIS"))
    (t,) = read_dem(f)
    np.testing.assert_array_equal(t.values, [[0, 1, 2], [3, 4, 5]])
    z = tmp_path / "FG-GML-dl.zip"
    with zipfile.ZipFile(z, "w") as zz:
        zz.writestr("a.xml", gsi_xml(tuples, 3, 2, 35.0, 139.0, 35.0 + 2 / 4800, 139.0 + 3 / 4800))
        zz.writestr("b.xml", gsi_xml(tuples, 3, 2, 35.0, 139.1, 35.0 + 2 / 4800, 139.1 + 3 / 4800))
        zz.writestr("readme.txt", "not a DEM")
    assert reader_for(z)[0] == "gsi_dem"
    tiles = read_dem(z)
    assert [r.path.split("!")[1] for r in tiles] == ["a.xml", "b.xml"]
    np.testing.assert_array_equal(tiles[0].north_up(), [[0, 1, 2], [3, 4, 5]])


def test_gsi_damaged_files_are_errors(tmp_path):
    f = tmp_path / "long.xml"
    f.write_bytes(gsi_xml([("地表面", "1.0")] * 7, 3, 2, 35.0, 139.0, 35.001, 139.001))
    with pytest.raises(CCDError, match="overflow.*long.xml|long.xml.*overflow"):
        read_dem(f)
    g = tmp_path / "bad.xml"
    g.write_bytes(gsi_xml([("地表面", "1.0"), ("地表面", "abc")], 3, 2, 35.0, 139.0, 35.001, 139.001))
    with pytest.raises(CCDError, match=r"bad.xml.*tupleList line 2"):
        read_dem(g)
    h = tmp_path / "trunc.xml"
    h.write_bytes(gsi_xml([("地表面", "1.0")], 3, 2, 35.0, 139.0, 35.001, 139.001)[:300])
    with pytest.raises(CCDError, match="trunc.xml.*not well-formed"):
        read_dem(h)


# ------------------------------------------------------------------------------------- ESRI ASCII
def test_esri_ascii_merewether(root):
    (t,) = read_dem(root / "data" / MEREWETHER, format="esri_ascii")
    assert t.values.shape == (416, 321)
    assert t.crs.to_epsg() == 32756                     # from the old-style ARC/INFO .prj beside the zip
    assert t.dx == pytest.approx(0.99993681000029)
    # xllcorner + half a cell = first cell centre
    assert t.x0 == pytest.approx(382249.79174463 + 0.99993681000029 / 2)
    assert t.y0 == pytest.approx(6354265.4322858 + 0.99993681000029 / 2)
    nw = t.north_up()
    assert np.isnan(nw[0, 0])                           # the file's first value is -9999
    assert nw[0, 1] == 42.9475 and nw[0, 2] == 43.056   # the next ones, read by hand
    assert int(np.isnan(t.values).sum()) == 73
    assert np.nanmin(t.values) == pytest.approx(16.4731) and np.nanmax(t.values) == pytest.approx(51.9693)


def test_esri_ascii_center_header_and_wkt_prj(tmp_path):
    a = np.array([[1.0, 2.0, 3.0], [4.0, np.nan, 6.0]])
    f = write_asc(tmp_path / "g.asc", a, 100.0, 200.0, 5.0, corner=False)
    f.with_suffix(".prj").write_text('PROJCS["WGS_1984_UTM_Zone_54N",GEOGCS["GCS_WGS_1984",DATUM["D_WGS_1984",'
                                     'SPHEROID["WGS_1984",6378137.0,298.257223563]],PRIMEM["Greenwich",0.0],'
                                     'UNIT["Degree",0.0174532925199433]],PROJECTION["Transverse_Mercator"],'
                                     'PARAMETER["False_Easting",500000.0],PARAMETER["False_Northing",0.0],'
                                     'PARAMETER["Central_Meridian",141.0],PARAMETER["Scale_Factor",0.9996],'
                                     'PARAMETER["Latitude_Of_Origin",0.0],UNIT["Meter",1.0]]')
    (t,) = read_dem(f)
    assert (t.x0, t.y0) == (100.0, 200.0)                # xllcenter: no half-cell shift
    np.testing.assert_array_equal(t.north_up(), a)
    assert t.crs.is_projected and "54N" in t.crs.name
    body = f.read_text().splitlines()
    (tmp_path / "short.asc").write_text("\n".join(body[:-1]) + "\n")
    with pytest.raises(CCDError, match=r"short.asc.*3 values for a 2 x 3 grid"):
        read_dem(tmp_path / "short.asc", crs="EPSG:32654")


# ------------------------------------------------------------------------------ GeoTIFF and netCDF
def test_geotiff_north_up_with_nodata(tmp_path):
    rasterio = pytest.importorskip("rasterio")
    from rasterio.transform import Affine

    a = np.arange(12, dtype=np.float32).reshape(3, 4)      # row 0 north
    a[1, 2] = -32768
    f = tmp_path / "dem.tif"
    with rasterio.open(f, "w", driver="GTiff", width=4, height=3, count=1, dtype="float32",
                       crs="EPSG:6677", transform=Affine(5.0, 0.0, 1000.0, 0.0, -5.0, 2015.0), nodata=-32768) as dst:
        dst.write(a, 1)
    (t,) = read_dem(f)
    assert t.crs.to_epsg() == 6677
    assert (t.x0, t.y0, t.dx, t.dy) == (1002.5, 2002.5, 5.0, 5.0)   # centres; row 0 of values is south
    assert t.values[0, 0] == 8.0 and t.values[2, 0] == 0.0
    assert np.isnan(t.north_up()[1, 2]) and int(np.isnan(t.values).sum()) == 1


def test_netcdf_xy_latlon_and_ccd_grid(tmp_path):
    v = np.array([[1.0, 2.0, 3.0], [4.0, 5.0, np.nan]])
    f = tmp_path / "ll.nc"
    xr.Dataset({"z": (("lat", "lon"), v, {"units": "m"})},
               coords={"lat": ("lat", [35.01, 35.0], {"units": "degrees_north"}),
                       "lon": ("lon", [139.0, 139.01, 139.02], {"units": "degrees_east"})}).to_netcdf(f)
    (t,) = read_dem(f)
    assert t.crs.to_epsg() == 4326                          # lat/lon without grid mapping
    assert t.y0 == 35.0 and t.dy == pytest.approx(0.01)     # descending latitude flipped
    np.testing.assert_array_equal(t.values, v[::-1])
    spec = GridSpec(500.0, 600.0, 2.0, 4, 3)
    g = tmp_path / "ccd.nc"
    e = np.arange(12.0).reshape(3, 4)
    write_grid(g, spec, {"elevation": e}, "EPSG:6677", "test")
    (c,) = read_dem(g)                                      # a CCD GRID reads back as a DEM
    assert c.crs.to_epsg() == 6677 and (c.x0, c.y0, c.dx, c.dy) == (500.0, 600.0, 2.0, 2.0)
    np.testing.assert_array_equal(c.values, e)


# ------------------------------------------------------------------------- registry and bad input
def test_registry_by_name_extension_and_user_reader(tmp_path, test_data):
    assert {"esri_ascii", "gsi_dem", "geotiff", "netcdf"} <= set(readers())
    f = tmp_path / "flat.xyz"
    f.write_text("7.5")

    @register("flat_xyz", extensions=(".xyz",))
    def read_flat(path, *, crs=None, **_):
        val = float(open(path).read())
        return [DemRaster(np.full((2, 2), val), 0.0, 0.0, 1.0, 1.0, crs, str(path))]

    try:
        assert reader_for(f)[0] == "flat_xyz"
        (t,) = read_dem(f, crs="EPSG:32654")                  # chosen by the extension
        assert t.values[0, 0] == 7.5 and t.crs.to_epsg() == 32654
        (t,) = read_dem(f, format="flat_xyz", crs="EPSG:32654")  # chosen by name
        assert t.meta["format"] == "flat_xyz"
    finally:
        unregister("flat_xyz")
    # a plug-in named "module:function" needs no registration
    (t,) = read_dem(test_data / GSI_TILE, format="scripts.dem_readers.gsi_dem:read_gsi_dem")
    assert t.values.shape == (150, 225)
    with pytest.raises(CCDError, match=r"flat.xyz.*unknown DEM file format"):
        read_dem(f)
    with pytest.raises(CCDError, match=r"flat.xyz.*unknown DEM format 'nope'"):
        read_dem(f, format="nope")


def test_empty_and_all_nodata_dems_name_the_file(tmp_path):
    empty = tmp_path / "empty.asc"
    empty.write_text("")
    with pytest.raises(CCDError, match=r"empty.asc.*empty"):
        read_dem(empty, crs="EPSG:32756")
    zero = tmp_path / "zero.asc"
    zero.write_text("ncols 0\nnrows 0\nxllcorner 0\nyllcorner 0\ncellsize 1\n")
    with pytest.raises(CCDError, match=r"zero.asc.*empty"):
        read_dem(zero, crs="EPSG:32756")
    nod = write_asc(tmp_path / "nodata.asc", np.full((3, 3), np.nan), 0.0, 0.0, 1.0)
    with pytest.raises(CCDError, match=r"nodata.asc.*no valid elevation"):
        read_dem(nod, crs="EPSG:32756")
    g = tmp_path / "notuples.xml"                            # GSI with an empty tuple list = all no-data
    g.write_bytes(gsi_xml([], 3, 2, 35.0, 139.0, 35.001, 139.001))
    with pytest.raises(CCDError, match=r"notuples.xml.*no valid elevation"):
        read_dem(g)
    nocrs = write_asc(tmp_path / "nocrs.asc", np.ones((2, 2)), 0.0, 0.0, 1.0)
    with pytest.raises(CCDError, match=r"nocrs.asc.*no CRS"):
        read_dem(nocrs)
