"""Arrow (i) readers on the real GIS files and on small synthetic files; the reader registry."""

import math

import numpy as np
import pytest
import shapely
from pyproj import Geod

from ccd.errors import CCDError
from scripts.build_buildings import assemble, repair
from scripts.building_readers import READERS, read_footprints, reader_for, register_reader
from scripts.building_readers._base import FootprintBuilder, source_crs
from test_buildings_helpers import UTM56S, box, feature, write_geojson, write_shapefile

GSI = "gis/gsi_fgd/FGD_BldA_excerpt_Shinjuku_fgdconv.xml"
PLATEAU = "gis/plateau_yokosuka/52397519_bldg_6697_op.gml"
# measuredHeight of the 14 footprints of the PLATEAU tile in file order (13 buildings; the
# museum bldg_16418b2d... is two BuildingParts of 11.3 m and 9.7 m), read off the GML.
PLATEAU_HEIGHTS = [6.0, 3.2, 8.1, 8.3, 9.3, 5.0, 13.9, 6.4, 7.7, 11.3, 9.7, 7.5, 10.0, 5.7]
PLATEAU_STOREYS = [1, 0, 2, 2, 2, 0, 3, 1, 1, 2, 1, 2, 2, 1]


def _geodesic_areas(fp):
    """Ellipsoidal area (m^2) of each single-ring footprint of a lon/lat table (pyproj.Geod)."""
    geod = Geod(ellps="GRS80")
    out = []
    for r in range(len(fp.ring_offsets) - 1):
        ring = fp.coords[fp.ring_offsets[r]:fp.ring_offsets[r + 1]]
        out.append(abs(geod.polygon_area_perimeter(ring[:, 0], ring[:, 1])[0]))
    return np.array(out)


def test_registry_picks_readers_by_extension_and_name(tmp_path):
    assert {"shapefile", "geojson", "gsi_bld", "plateau", "merewether_csv"} <= set(READERS)
    assert reader_for("a/b.SHP").name == "shapefile"
    assert reader_for("x.geojson").name == "geojson"
    assert reader_for("x.gml").name == "plateau"
    assert reader_for("x.xml").name == "gsi_bld"
    assert reader_for("x.txt", "merewether_csv").name == "merewether_csv"


def test_user_can_register_a_reader(tmp_path):
    @register_reader("test_points", extensions=(".tpt",))
    def read_tpt(path, *, crs=None):
        b = FootprintBuilder(path)
        x, y = (float(v) for v in path.read_text().split())
        b.add([[[(x, y), (x + 10, y), (x + 10, y + 10), (x, y + 10)]]], "only", "line 1",
              height=12.0)
        return b.finish(source_crs(path, None, crs))

    try:
        f = tmp_path / "one.tpt"
        f.write_text("382100 6354100")
        fp = read_footprints(f, crs=UTM56S)
        assert len(fp) == 1 and fp.height[0] == 12.0 and fp.crs.to_epsg() == 32756
    finally:
        READERS.pop("test_points")


def test_unknown_extension_and_unknown_format_name_the_file(tmp_path):
    f = tmp_path / "city.kml"
    f.write_text("<kml/>")
    with pytest.raises(CCDError, match=r"city\.kml.*no building reader.*'\.kml'"):
        read_footprints(f)
    with pytest.raises(CCDError, match=r"city\.kml.*unknown building format 'geojsn'.*"
                                       r"did you mean 'geojson'"):
        read_footprints(f, format="geojsn")


def test_gsi_blda_excerpt_three_polygons_lat_lon_swapped_and_types(test_data):
    fp = read_footprints(test_data / GSI)
    assert len(fp) == 3
    assert fp.crs.to_epsg() == 6668                      # fguuid:jgd2011.bl
    assert list(fp.src_id) == ["K17_5026512840_298334", "K17_5026512840_298335",
                               "K17_5026512840_298336"]
    assert list(fp.type) == ["堅ろう建物", "普通建物", "普通建物"]
    # x is the longitude: the file's first position is "35.688618 139.708789472" (lat lon)
    assert fp.coords[0].tolist() == [139.708789472, 35.688618]
    assert np.all(np.isnan(fp.height))                    # BldA has no heights
    # Areas in JGD2011 zone IX (EPSG:6677, Tokyo) against the ellipsoidal area of the same
    # lat/lon rings: TM scale factor 0.9999 and ~12 km from the central meridian give an area
    # ratio 0.9998 +- 1e-5, so 5e-4 relative bounds both the parsing and the projection.
    cand, journal = assemble([fp], "EPSG:6677")
    geo = _geodesic_areas(fp)
    plane = shapely.area(cand.geoms)
    assert np.all(geo > 20) and np.all(geo < 200)
    np.testing.assert_allclose(plane, geo, rtol=5e-4)
    assert journal.counts().get("closed", 0) == 0 and journal.counts().get("repeated", 0) == 0


GSI_SPLIT = """<?xml version="1.0" encoding="utf-8"?>
<Dataset xmlns:gml="http://www.opengis.net/gml/3.2" xmlns="http://fgd.gsi.go.jp/spec/2008/FGD_GMLSchema" gml:id="D">
<BldA gml:id="B1"><area><gml:Surface gml:id="S1" srsName="fguuid:jgd2011.bl"><gml:patches><gml:PolygonPatch>
<gml:exterior><gml:Ring>
 <gml:curveMember><gml:Curve gml:id="c1"><gml:segments>
  <gml:LineStringSegment><gml:posList>35.0000 139.0000 35.0000 139.0010</gml:posList></gml:LineStringSegment>
  <gml:LineStringSegment><gml:posList>35.0000 139.0010 35.0010 139.0010</gml:posList></gml:LineStringSegment>
 </gml:segments></gml:Curve></gml:curveMember>
 <gml:curveMember><gml:Curve gml:id="c2"><gml:segments>
  <gml:LineStringSegment><gml:posList>35.0010 139.0010 35.0010 139.0000 35.0000 139.0000</gml:posList></gml:LineStringSegment>
 </gml:segments></gml:Curve></gml:curveMember>
</gml:Ring></gml:exterior>
<gml:interior><gml:Ring><gml:curveMember><gml:Curve gml:id="c3"><gml:segments><gml:LineStringSegment>
 <gml:posList>35.0004 139.0004 35.0006 139.0004 35.0006 139.0006 35.0004 139.0006 35.0004 139.0004</gml:posList>
</gml:LineStringSegment></gml:segments></gml:Curve></gml:curveMember></gml:Ring></gml:interior>
</gml:PolygonPatch></gml:patches></gml:Surface></area><type>普通建物</type></BldA>
</Dataset>
"""


def test_gsi_ring_split_over_curve_members_and_segments_with_hole(tmp_path):
    f = tmp_path / "split.xml"
    f.write_text(GSI_SPLIT, encoding="utf-8")
    fp = read_footprints(f)
    assert len(fp) == 1
    # exterior: 5 distinct joints joined without repeats (4 corners + closing), plus the hole
    assert np.diff(fp.ring_offsets).tolist() == [5, 5]
    cand, journal = assemble([fp], "EPSG:6677")
    assert journal.counts().get("repeated", 0) == 0   # the shared joints are not "repeated"
    g = shapely.get_geometry(cand.geoms[0], 0)
    assert len(g.interiors) == 1
    # 0.001 deg x 0.001 deg at 35 N minus a 0.0002 deg square hole: 96% of the outer area
    outer = shapely.Polygon(g.exterior).area
    assert g.area == pytest.approx(0.96 * outer, rel=1e-3)
    assert outer == pytest.approx(111.0e3 * 0.001 * 91.2e3 * 0.001, rel=0.01)


def test_gsi_reader_rejects_other_xml(tmp_path):
    f = tmp_path / "other.xml"
    f.write_text("<root><a/></root>")
    with pytest.raises(CCDError, match=r"other\.xml.*not the FGD Dataset"):
        read_footprints(f)
    f.write_text(GSI_SPLIT[: len(GSI_SPLIT) // 2])
    with pytest.raises(CCDError, match=r"other\.xml.*not well formed"):
        read_footprints(f)


def test_plateau_tile_13_buildings_with_heights_storeys_usage(test_data):
    fp = read_footprints(test_data / PLATEAU)
    buildings = {s.split("/")[0] for s in fp.src_id}
    assert len(buildings) == 13 and len(fp) == 14        # one building is two parts
    assert fp.height.tolist() == PLATEAU_HEIGHTS
    assert min(fp.height) == 3.2 and max(fp.height) == 13.9
    assert fp.storeys.tolist() == PLATEAU_STOREYS
    assert fp.type[0] == "422 文教厚生施設" and fp.type[1] == ""
    assert fp.crs.to_epsg() == 6668                      # horizontal part of EPSG:6697
    # "lat lon h": x must be the longitude near 139.74 E, y the latitude near 35.26 N
    assert np.all((fp.coords[:, 0] > 139.73) & (fp.coords[:, 0] < 139.75))
    assert np.all((fp.coords[:, 1] > 35.25) & (fp.coords[:, 1] < 35.27))
    assert fp.src_id[9] == "bldg_16418b2d-dc75-4731-ae04-90bbef1d66fe/1"


def test_plateau_lod1_solid_base_matches_lod0_footprint(test_data):
    lod0 = read_footprints(test_data / PLATEAU, footprint="lod0")
    lod1 = read_footprints(test_data / PLATEAU, footprint="lod1")
    assert len(lod1) == 14
    a0 = shapely.area(assemble([lod0], "EPSG:6677")[0].geoms)
    a1 = shapely.area(assemble([lod1], "EPSG:6677")[0].geoms)
    # PLATEAU derives LOD1 from the LOD0 outline extruded: same ring, so the same area
    np.testing.assert_allclose(a1, a0, rtol=1e-6)
    assert 8 < a0.min() and a0.max() < 2500


def test_merewether_60_house_csvs(root):
    from scripts.build_buildings import read_sources
    fps = read_sources([{"path": str(root / "data/merewether/houses"),
                         "format": "merewether_csv", "crs": UTM56S}])
    assert len(fps) == 60 and all(len(f) == 1 for f in fps)
    names = sorted(f.src_id[0] for f in fps)
    assert names[0] == "house000" and names[-1] == "house058" and "house032_033" in names
    xy = np.concatenate([f.coords for f in fps])
    # inside the DEM tile of the case (xll 382249.79, yll 6354265.43, 321 x 416 m)
    assert xy[:, 0].min() > 382249.79 and xy[:, 0].max() < 382249.79 + 321
    assert xy[:, 1].min() > 6354265.43 and xy[:, 1].max() < 6354265.43 + 416


def test_merewether_csv_bad_row_names_line(tmp_path):
    f = tmp_path / "h.csv"
    f.write_text("1,2\n3,4\n5,oops\n")
    with pytest.raises(CCDError, match=r"h\.csv, line 3.*not 'x,y'"):
        read_footprints(f, format="merewether_csv", crs=UTM56S)
    f.write_text("1,2\n3,4\n5,6\n")
    with pytest.raises(CCDError, match=r"h\.csv.*does not say which CRS"):
        read_footprints(f, format="merewether_csv")


def test_shapefile_reader_attributes_holes_and_multipart(tmp_path):
    outer = box(0, 0, 20, 20)[::-1]                      # clockwise: exterior
    hole = box(5, 5, 5, 5)                               # counter-clockwise: hole
    second = box(40, 0, 10, 10)[::-1]
    path = write_shapefile(tmp_path / "b.shp", [[outer, hole], [outer, hole, second]],
                           HEIGHT=[7.5, 0.0], FLOORS=[2, 0], ID=["a", "b"], USAGE=["RC", ""])
    fp = read_footprints(path)
    assert fp.crs.to_epsg() == 32756
    assert list(fp.src_id) == ["a", "b"]
    assert fp.height[0] == 7.5 and fp.storeys.tolist() == [2, 0] and fp.type[0] == "RC"
    assert np.diff(fp.geom_offsets).tolist() == [1, 2]  # second record: two parts
    assert np.diff(fp.part_offsets).tolist() == [2, 2, 1]  # hole assigned to its exterior
    # explicit mapping must name an existing attribute
    with pytest.raises(CCDError, match=r"b\.shp.*'HGT' \(fields.height\) does not exist"):
        read_footprints(path, fields={"height": "HGT"})


def test_truncated_shapefile_names_file(tmp_path):
    polys = [[box(30 * k, 0, 20, 20)[::-1]] for k in range(10)]
    path = write_shapefile(tmp_path / "t.shp", polys)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    # (the match starts after the path: pytest's tmp folder name contains "truncated" itself)
    with pytest.raises(CCDError, match=r"t\.shp: cannot (open|read).* -- fix: the file is "
                                       r"truncated or corrupt"):
        read_footprints(path)
    # a truncated .dbf is caught too
    path = write_shapefile(tmp_path / "d.shp", polys)
    dbf = path.with_suffix(".dbf")
    dbf.write_bytes(dbf.read_bytes()[:40])
    with pytest.raises(CCDError, match=r"d\.shp: cannot (open|read)"):
        read_footprints(path)


def test_shapefile_without_prj_needs_crs(tmp_path):
    path = write_shapefile(tmp_path / "n.shp", [[box(0, 0, 10, 10)[::-1]]], crs=None)
    with pytest.raises(CCDError, match=r"n\.shp.*does not say which CRS"):
        read_footprints(path)
    assert read_footprints(path, crs=UTM56S).crs.to_epsg() == 32756


def test_geojson_reader_crs84_default_properties_and_rejections(tmp_path):
    lonlat = [[151.75, -32.94], [151.7501, -32.94], [151.7501, -32.9399], [151.75, -32.9399],
              [151.75, -32.94]]
    f = write_geojson(tmp_path / "b.geojson", [
        feature([lonlat], height=9.0, levels=3, building="house"),
        {"type": "Feature", "geometry": {"type": "Point", "coordinates": [151.75, -32.94]},
         "properties": {}},
        {"type": "Feature", "geometry": None, "properties": {}},
    ], crs=None)
    fp = read_footprints(f)
    assert fp.crs.to_string() == "OGC:CRS84"
    assert len(fp) == 1 and fp.height[0] == 9.0 and fp.storeys[0] == 3 and fp.type[0] == "house"
    rejected = [m for i, k, m in fp.events if k == "rejected"]
    assert len(rejected) == 2 and "feature 1" in rejected[0] and "Point" in rejected[0]
    f.write_text('{"type": "FeatureCollection", "features": [')
    with pytest.raises(CCDError, match=r"b\.geojson, line 1.*not valid JSON"):
        read_footprints(f)


def test_reader_options_that_do_not_apply_are_errors(test_data):
    with pytest.raises(CCDError, match=r"option 'footprint' does not apply to the gsi_bld"):
        read_footprints(test_data / GSI, footprint="lod1")
    # defaults ('' / auto / all-empty mapping) are fine
    assert len(read_footprints(test_data / GSI, footprint="auto",
                               fields={"id": "", "height": ""})) == 3


def test_repair_is_not_needed_for_real_files(test_data):
    fps = [read_footprints(test_data / GSI), read_footprints(test_data / PLATEAU)]
    cand, journal = assemble(fps, "EPSG:6677")
    out = repair(cand, journal)
    assert len(out) == 17 and all(shapely.is_valid(out.geoms))
    assert not math.isnan(out.height[-1])


def test_folder_source_reads_shapefile_once_and_names_unknown_files(tmp_path, caplog):
    from ccd.shape import write_buildings
    from scripts.build_buildings import buildings_config, build_buildings, read_sources

    folder = tmp_path / "layer"
    folder.mkdir()
    f = write_geojson(tmp_path / "b.geojson", [feature([box(0, 0, 10, 10)], height=6.0)])
    from test_buildings_helpers import DOMAIN
    c = buildings_config(sources=[{"path": str(f)}])
    layer, _, _ = build_buildings(c["sources"], UTM56S, DOMAIN, c)
    write_buildings(folder / "city.shp", layer)         # .shp + 5 sidecars in the folder
    fps = read_sources([{"path": str(folder)}])
    assert len(fps) == 1 and fps[0].path.endswith("city.shp") and fps[0].height[0] == 6.0
    (folder / "README.txt").write_text("notes")
    with caplog.at_level("WARNING"):
        assert len(read_sources([{"path": str(folder), "format": "shapefile"}])) == 1
    assert "README.txt: skipped, not a shapefile file" in caplog.text
    with pytest.raises(CCDError, match=r"README\.txt: no building reader"):
        read_sources([{"path": str(folder)}])


def test_ogr_reader_reads_geopackage_and_flatgeobuf_like_the_shapefile(tmp_path):
    """Any OGR source through pyogrio: the GeoPackage written beside a CCD layer and a FlatGeobuf
    copy give the same footprints, heights and CRS as the shapefile itself; a hole survives."""
    import pyogrio
    import shapely
    from pyogrio.raw import read, write

    from ccd.shape import write_buildings
    from scripts.build_buildings import buildings_config, build_buildings, read_sources
    from test_buildings_helpers import DOMAIN

    hole = box(5, 5, 5, 5)[::-1]  # clockwise: a hole
    f = write_geojson(tmp_path / "b.geojson", [feature([box(0, 0, 20, 20), hole], height=6.0),
                                               feature([box(30, 0, 10, 8)], height=3.0)])
    c = buildings_config(sources=[{"path": str(f)}])
    layer, _, _ = build_buildings(c["sources"], UTM56S, DOMAIN, c)
    shp = write_buildings(tmp_path / "city.shp", layer)
    meta, _, wkb, cols = read(tmp_path / "city.gpkg")
    write(str(tmp_path / "city.fgb"), wkb, field_data=cols, fields=meta["fields"],
          geometry_type="Polygon", crs=meta["crs"], driver="FlatGeobuf")
    ref = read_sources([{"path": str(shp)}])[0]
    for name in ("city.gpkg", "city.fgb"):
        fp = read_sources([{"path": str(tmp_path / name)}])[0]
        assert fp.crs.to_epsg() == 32756, name
        assert sorted(fp.height) == sorted(ref.height) == [3.0, 6.0], name
        assert len(fp) == len(ref) == 2
    assert pyogrio.read_info(tmp_path / "city.fgb")["features"] == 2
    assert sorted(round(shapely.from_wkb(g).area, 6) for g in wkb) == [80.0, 375.0]  # hole kept


def test_ogr_reader_names_a_broken_file(tmp_path):
    from scripts.build_buildings import read_sources

    bad = tmp_path / "broken.gpkg"
    bad.write_bytes(b"not a geopackage")
    with pytest.raises(CCDError, match=r"broken\.gpkg: GDAL cannot open it as a vector source.*fix"):
        read_sources([{"path": str(bad)}])


def test_shapefile_and_geojson_read_through_gdal_keep_ids_encoding_and_crs(tmp_path):
    """Shapefile and GeoJSON go through GDAL (pyogrio) like every OGR source; what their own
    readers gave stays: GeoJSON feature ids (integer and string) as source ids, the legacy crs
    member, a shapefile's code page from its .cpg (1252), doubles from the .dbf."""
    import json

    import shapefile

    ring = [[382300.0, 6354500.0], [382310.0, 6354500.0], [382310.0, 6354510.0],
            [382300.0, 6354510.0], [382300.0, 6354500.0]]
    doc = {"type": "FeatureCollection",
           "crs": {"type": "name", "properties": {"name": "EPSG:32756"}},
           "features": [{"type": "Feature", "id": 17, "properties": {"levels": 2},
                         "geometry": {"type": "Polygon", "coordinates": [ring]}},
                        {"type": "Feature", "id": "b-2", "properties": {},
                         "geometry": {"type": "Polygon", "coordinates": [ring]}}]}
    (tmp_path / "i.geojson").write_text(json.dumps(doc))
    fp = read_footprints(tmp_path / "i.geojson")
    assert list(fp.src_id) == ["17", "b-2"] and fp.storeys.tolist() == [2, 0]
    assert fp.crs.to_epsg() == 32756
    with shapefile.Writer(str(tmp_path / "c.shp"), shapeType=shapefile.POLYGON,
                          encoding="cp1252") as w:
        w.field("NAME", "C", size=20)
        w.field("HEIGHT", "F", size=12, decimal=3)
        w.poly([ring[::-1]])
        w.record("Café Müller", 6.5)
    (tmp_path / "c.cpg").write_text("1252")
    from pyproj import CRS

    (tmp_path / "c.prj").write_text(CRS.from_epsg(32756).to_wkt("WKT1_ESRI"))
    fp = read_footprints(tmp_path / "c.shp", fields={"id": "NAME"})
    assert list(fp.src_id) == ["Café Müller"] and fp.height.tolist() == [6.5]
    assert fp.crs.to_epsg() == 32756


def test_geometries_geos_refuses_are_read_raw_or_rejected(tmp_path):
    """GEOS will not build an unclosed ring or a one-point line; the first is read from the WKB as
    written (the cleaner closes it later; here inside a MultiPolygon), the second rejected like any
    non-polygon, with the feature named."""
    ring = [[382300.0, 6354500.0], [382310.0, 6354500.0], [382310.0, 6354510.0],
            [382300.0, 6354510.0]]                                   # not closed
    closed = [[382320.0, 6354500.0], [382330.0, 6354500.0], [382330.0, 6354510.0],
              [382320.0, 6354500.0]]
    f = write_geojson(tmp_path / "raw.geojson", [
        {"type": "Feature", "properties": {"id": "m"},
         "geometry": {"type": "MultiPolygon", "coordinates": [[ring], [closed]]}},
        {"type": "Feature", "properties": {"id": "l"},
         "geometry": {"type": "LineString", "coordinates": [[382300.0, 6354500.0]]}},
    ])
    fp = read_footprints(f)
    assert list(fp.src_id) == ["m"] and np.diff(fp.geom_offsets).tolist() == [2]
    first = fp.coords[fp.ring_offsets[fp.part_offsets[0]]:fp.ring_offsets[fp.part_offsets[0] + 1]]
    assert first.shape[0] == 4  # as written: the cleaner closes it
    rejected = [m for i, k, m in fp.events if k == "rejected"]
    assert len(rejected) == 1 and "feature 1" in rejected[0], rejected
