"""Arrow (i) cleaning: reprojection, ring hygiene, repair, clipping, parts, holes, slivers,
duplicates, the whole rule on Merewether and bad input leaving no output."""

import logging

import numpy as np
import pytest
from pyproj import Geod

from ccd.errors import CCDError
from ccd.shape import read_buildings
from scripts.build_buildings import (buildings_config, build_buildings, clean_rings,
                                     reproject_coords, run)
from test_buildings_helpers import DOMAIN, UTM56S, X0, Y0, box, feature, write_geojson, \
    write_shapefile


def _build(tmp_path, features, **cfg):
    f = write_geojson(tmp_path / "b.geojson", features)
    c = buildings_config(sources=[{"path": str(f)}], **cfg)
    return build_buildings(c["sources"], UTM56S, DOMAIN, c)


# --------------------------------------------------------------------------- reprojection

def test_crs_round_trip_lat_lon_plane_lat_lon_below_1mm():
    # Sendai area (JGD2011 plane rectangular zone X, EPSG:6678) on a 0.2 deg grid of points
    lon, lat = np.meshgrid(np.linspace(140.7, 141.1, 9), np.linspace(38.1, 38.4, 7))
    ll = np.column_stack([lon.ravel(), lat.ravel()])
    xy = reproject_coords(ll, "EPSG:6668", "EPSG:6678")
    back = reproject_coords(xy, "EPSG:6678", "EPSG:6668")
    _, _, dist = Geod(ellps="GRS80").inv(ll[:, 0], ll[:, 1], back[:, 0], back[:, 1])
    assert np.max(np.abs(dist)) < 1e-3
    # and the mapping itself is right: the zone X origin (40 N, 140 deg 50' E) maps to (0, 0),
    # and x grows eastward (always_xy: x = easting although EPSG:6678 lists northing first)
    o = reproject_coords(np.array([[140 + 50 / 60, 40.0], [141.0, 40.0]]), "EPSG:6668",
                         "EPSG:6678")
    assert np.abs(o[0]).max() < 1e-6
    # 10' of longitude along 40 N: arc = N(phi) cos(phi) dlon, times the zone's scale k0 =
    # 0.9999. At 14 km from the central meridian the TM scale grows by x^2/2R^2 = 2.5e-6
    # (0.04 m) and the parallel curves north by y = x^2 tan(phi) / 2N = 13.3 m; 0.5 m bounds the
    # neglected higher-order terms with a wide margin.
    a, f = 6378137.0, 1 / 298.257222101
    e2, phi = f * (2 - f), np.radians(40.0)
    n = a / np.sqrt(1 - e2 * np.sin(phi) ** 2)
    arc = n * np.cos(phi) * np.radians(10 / 60) * 0.9999
    assert o[1, 0] == pytest.approx(arc, abs=0.5)
    assert o[1, 1] == pytest.approx(arc ** 2 * np.tan(phi) / (2 * n), abs=0.5)


def test_swapped_axes_are_detected():
    with pytest.raises(CCDError, match="not a longitude, latitude"):
        reproject_coords(np.array([[35.0, 139.0]]), "EPSG:6668", "EPSG:6677")


# --------------------------------------------------------------------------- ring hygiene

def test_clean_rings_closes_removes_repeats_and_flags_degenerate():
    rings = [
        [[0, 0], [1, 0], [1, 1], [0, 1]],                    # open
        [[0, 0], [1, 0], [1, 0], [1, 1], [0, 1], [0, 0]],    # a repeat, closed
        [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [0, 0]],    # a repeat across the joint
        [[0, 0], [1, 1], [0, 0]],                             # degenerate
    ]
    coords = np.concatenate([np.array(r, float) for r in rings])
    out, out_len, was_open, n_rep, degen = clean_rings(coords, [len(r) for r in rings], 1e-3)
    assert was_open.tolist() == [True, False, False, False]
    assert n_rep.tolist() == [0, 1, 1, 0]
    assert degen.tolist() == [False, False, False, True]
    assert out_len.tolist() == [5, 5, 5, 0]
    for k in range(3):
        r = out[5 * k:5 * k + 5]
        assert r[0].tolist() == r[-1].tolist() == [0.0, 0.0]
        assert r[1:4].tolist() == [[1, 0], [1, 1], [0, 1]]


def test_unclosed_ring_closed_and_logged(tmp_path):
    ring = box(10, 10, 10, 10)[:-1]                           # not closed
    layer, journal, rep = _build(tmp_path, [feature([ring], id="open")])
    assert rep["closed"] == 1 and len(layer) == 1
    assert layer.geometries[0].area == pytest.approx(100.0)
    msg = journal.messages("closed")[0]
    assert "b.geojson feature 0 [open]" in msg and "unclosed" in msg


def test_repeated_vertices_removed(tmp_path):
    r = box(10, 10, 10, 10)
    ring = [r[0], r[1], r[1], r[1], r[2], r[3], r[4]]
    layer, journal, rep = _build(tmp_path, [feature([ring])])
    assert rep["repeated"] == 1 and "2 repeated" in journal.messages("repeated")[0]
    assert len(layer.geometries[0].exterior.coords) == 5


# --------------------------------------------------------------------------- self-intersection

BOWTIE = [[X0 + 100, Y0 + 100], [X0 + 120, Y0 + 120], [X0 + 120, Y0 + 100],
          [X0 + 100, Y0 + 120], [X0 + 100, Y0 + 100]]


def test_bowtie_repaired_into_two_triangles_naming_file_and_record(tmp_path, caplog):
    feats = [feature([box(0, 0, 10, 10)]), feature([box(20, 0, 10, 10)]),
             feature([BOWTIE], id="bow")]
    with caplog.at_level(logging.INFO, logger="build_buildings"):
        layer, journal, rep = _build(tmp_path, feats)
    assert rep["repaired"] == 1 and rep["split"] == 1 and len(layer) == 4
    msg = journal.messages("repaired")[0]
    assert "b.geojson feature 2 [bow]" in msg and "Self-intersection" in msg
    tri = [g for g, s in zip(layer.geometries, layer.attrs["src_id"]) if s == "bow"]
    # the two lobes of a 20 x 20 bow-tie are triangles of 20 * 10 / 2 = 100 m^2 each
    assert [round(t.area, 6) for t in tri] == [100.0, 100.0]
    logged = [r.getMessage() for r in caplog.records if "[repaired]" in r.getMessage()]
    assert logged and "feature 2" in logged[0] and "-> bid 3, 4" in logged[0]


def test_bowtie_rejected_with_reason_or_error(tmp_path):
    feats = [feature([box(0, 0, 10, 10)]), feature([BOWTIE], id="bow")]
    layer, journal, rep = _build(tmp_path, feats, invalid="drop")
    assert len(layer) == 1 and rep["rejected"] == 1
    msg = journal.messages("rejected")[0]
    assert "b.geojson feature 1 [bow]" in msg and "Self-intersection" in msg
    with pytest.raises(CCDError, match=r"b\.geojson feature 1 \[bow\]: invalid footprint: "
                                       r"Self-intersection"):
        _build(tmp_path, feats, invalid="error")


def test_collinear_polygon_rejected(tmp_path):
    flat = [[X0 + 1, Y0 + 1], [X0 + 5, Y0 + 1], [X0 + 9, Y0 + 1], [X0 + 1, Y0 + 1]]
    layer, journal, rep = _build(tmp_path, [feature([box(0, 0, 10, 10)]), feature([flat])])
    assert len(layer) == 1 and rep["rejected"] == 1
    assert "no area left" in journal.messages("rejected")[0]


# --------------------------------------------------------------------------- parts, holes

def test_multipolygon_split_into_parts_with_attributes(tmp_path):
    mp = [[box(0, 0, 10, 10)], [box(50, 0, 8, 8)]]
    layer, journal, rep = _build(tmp_path, [feature(mp, multi=True, id="m", height=7.0)])
    assert len(layer) == 2 and rep["split"] == 1
    assert layer.attrs["src_id"].tolist() == ["m", "m"]
    assert layer.attrs["height"].tolist() == [7.0, 7.0]
    assert sorted(layer.attrs["area"].round(6)) == [64.0, 100.0]
    assert layer.attrs["bid"].tolist() == [1, 2]


def test_overlapping_parts_of_one_building_are_merged(tmp_path):
    mp = [[box(0, 0, 10, 10)], [box(5, 0, 10, 10)]]
    layer, journal, rep = _build(tmp_path, [feature(mp, multi=True)])
    assert len(layer) == 1 and rep["merged"] == 1
    assert layer.geometries[0].area == pytest.approx(150.0)


def test_courtyard_hole_kept(tmp_path):
    layer, journal, rep = _build(tmp_path, [feature([box(0, 0, 30, 30), box(10, 10, 10, 10)])])
    g = layer.geometries[0]
    assert len(g.interiors) == 1 and g.area == pytest.approx(800.0)
    assert layer.attrs["area"][0] == pytest.approx(800.0)
    assert rep["holes"] == 1 and "1 hole(s)" in journal.messages("holes")[0]


# --------------------------------------------------------------------------- slivers, clip

def test_sliver_below_min_area_dropped(tmp_path):
    feats = [feature([box(0, 0, 10, 10)]), feature([box(50, 0, 1.0, 1.5)], id="tiny")]
    layer, journal, rep = _build(tmp_path, feats, min_area=4.0)
    assert len(layer) == 1 and rep["sliver"] == 1
    assert "[tiny]" in journal.messages("sliver")[0] and "1.500 m2" in journal.messages("sliver")[0]
    layer, _, _ = _build(tmp_path, feats, min_area=1.0)
    assert len(layer) == 2


@pytest.mark.parametrize("mode,areas", [("intersect", [100.0, 60.0, 40.0]),
                                        ("centroid", [100.0, 100.0]), ("within", [100.0])])
def test_clip_modes(tmp_path, mode, areas):
    feats = [feature([box(100, 100, 10, 10)]),
             feature([box(-6, 100, 10, 10)]),             # 6 m outside the west edge
             feature([box(200, -4, 10, 10)]),             # 4 m outside the south edge
             feature([box(-40, 100, 10, 10)])]            # fully outside
    layer, journal, rep = _build(tmp_path, feats, clip={"mode": mode})
    if mode == "intersect":
        assert rep["clipped"] == 2
    assert sorted(np.round(layer.attrs["area"], 6), reverse=True) == areas
    assert rep["outside"] == 4 - len(areas)


def test_heights_estimated_from_full_area_before_clipping(tmp_path):
    # 40 x 40 = 1600 m^2 (2 storeys by the default relation); clipped to 40 x 1 m it stays 2
    layer, _, _ = _build(tmp_path, [feature([box(0, -39, 40, 40)])], min_area=1.0)
    assert layer.attrs["area"][0] == pytest.approx(40.0)
    assert layer.attrs["storeys"][0] == 2 and layer.attrs["h_source"][0] == "estimated"


def test_no_building_in_domain_is_an_error(tmp_path):
    with pytest.raises(CCDError, match=r"no building left inside the domain.*x 382900"):
        _build(tmp_path, [feature([box(900, 0, 10, 10)])])


# --------------------------------------------------------------------------- duplicates

def test_duplicate_removed_measured_one_kept(tmp_path):
    a = feature([box(0, 0, 10, 10)], id="first")                       # no height
    b = feature([box(0.1, 0, 10, 10)], id="second", height=8.0)       # measured, IoU 0.98
    c = feature([box(30, 0, 10, 10)], id="other")
    layer, journal, rep = _build(tmp_path, [a, b, c])
    assert rep["duplicate"] == 1 and len(layer) == 2
    assert layer.attrs["src_id"].tolist() == ["second", "other"]
    assert layer.attrs["h_source"].tolist() == ["measured", "estimated"]
    msg = journal.messages("duplicate")[0]
    assert "[first]" in msg and "duplicate of" in msg and "[second]" in msg


def test_duplicate_across_two_sources(tmp_path):
    f1 = write_geojson(tmp_path / "one.geojson", [feature([box(0, 0, 10, 10)], id="a")])
    f2 = write_shapefile(tmp_path / "two.shp", [[box(0, 0, 10, 10)[::-1]]], ID=["b"])
    c = buildings_config(sources=[{"path": str(f1)}, {"path": str(f2)}])
    layer, journal, rep = build_buildings(c["sources"], UTM56S, DOMAIN, c)
    assert len(layer) == 1 and layer.attrs["src_id"][0] == "a" and rep["duplicate"] == 1
    assert "two.shp record 0 [b]" in journal.messages("duplicate")[0]


def test_aggregate_keep_parts_or_keep_aggregate(tmp_path):
    whole = feature([box(0, 0, 20, 10)], id="whole")
    left = feature([box(0, 0, 10, 10)], id="left")
    right = feature([box(10, 0, 10, 10)], id="right")
    layer, journal, rep = _build(tmp_path, [left, right, whole])
    assert layer.attrs["src_id"].tolist() == ["left", "right"] and rep["aggregate"] == 1
    layer, journal, rep = _build(tmp_path, [left, right, whole],
                                 duplicates={"aggregates": "keep_aggregate"})
    assert layer.attrs["src_id"].tolist() == ["whole"] and rep["aggregate"] == 2


def test_partial_overlap_kept_and_reported(tmp_path):
    layer, journal, rep = _build(tmp_path, [feature([box(0, 0, 10, 10)]),
                                            feature([box(8, 0, 10, 10)])])
    assert len(layer) == 2 and rep["overlap"] == 1
    assert "by 20.00 m2" in journal.messages("overlap")[0]


# --------------------------------------------------------------------------- the rule

def test_merewether_rule_writes_layer_and_resolves_house032_033(root, tmp_path, caplog):
    c = buildings_config(sources=[{"path": str(root / "data/merewether/houses"),
                                   "format": "merewether_csv", "crs": UTM56S}])
    domain = {"xmin": 382250.0, "ymin": 6354265.0, "xmax": 382570.0, "ymax": 6354680.0}
    out = tmp_path / "ccd" / "buildings_intact.shp"
    with caplog.at_level(logging.INFO, logger="build_buildings"):
        rep = run(c["sources"], UTM56S, domain, c, out, history="test")
    assert rep["read"] == 60 and rep["closed"] == 60        # the CSV rings are all open
    # house032_033.csv is exactly house032 + house033 (an aggregate: the parts are kept), and
    # house030 lies entirely inside house029 (dropped as contained): 60 - 2 = 58 houses
    assert rep["aggregate"] == 1 and rep["contained"] == 1 and rep["written"] == 58
    text = "\n".join(r.getMessage() for r in caplog.records)
    assert "house032_033.csv record 0 [house032_033] (dropped) [aggregate]" in text
    assert "house030.csv record 0 [house030] (dropped) [contained]" in text
    layer = read_buildings(out)
    assert len(layer) == 58 and layer.crs.to_epsg() == 32756
    assert sorted(layer.attrs["bid"]) == list(range(1, 59))
    ids = set(layer.attrs["src_id"])
    assert {"house032", "house033"} <= ids and "house032_033" not in ids
    assert set(layer.attrs["h_source"]) == {"estimated"}
    assert np.all(layer.attrs["height"] > 3) and np.all(layer.attrs["storeys"] >= 1)
    assert layer.history[-1] == "test"


def test_bad_input_leaves_no_output(tmp_path):
    (tmp_path / "in").mkdir()
    good = write_geojson(tmp_path / "in" / "a.geojson", [feature([box(0, 0, 10, 10)])])
    bad = write_shapefile(tmp_path / "in" / "broken.shp",
                          [[box(30 * k, 0, 20, 20)[::-1]] for k in range(10)])
    bad.write_bytes(bad.read_bytes()[:300])                    # truncated
    unknown = tmp_path / "in" / "x.dxf"
    unknown.write_text("0\nSECTION\n")
    out_dir = tmp_path / "out"
    for second, problem in ((bad, "cannot"), (unknown, "no building reader")):
        c = buildings_config(sources=[{"path": str(good)}, {"path": str(second)}])
        with pytest.raises(CCDError, match=problem) as err:
            run(c["sources"], UTM56S, DOMAIN, c, out_dir / "buildings_intact.shp")
        assert str(err.value).startswith(str(second))
        assert not out_dir.exists() or list(out_dir.iterdir()) == []


def test_failure_while_writing_leaves_no_partial_files(tmp_path, monkeypatch):
    import ccd.shape

    f = write_geojson(tmp_path / "b.geojson", [feature([box(20 * k, 0, 10, 10)])
                                               for k in range(5)])
    c = buildings_config(sources=[{"path": str(f)}])
    calls = {"n": 0}
    real = ccd.shape._rings

    def failing(poly):  # the disk fills up after the third polygon
        calls["n"] += 1
        if calls["n"] > 3:
            raise OSError("No space left on device")
        return real(poly)

    monkeypatch.setattr(ccd.shape, "_rings", failing)
    out_dir = tmp_path / "out"
    with pytest.raises(OSError):
        run(c["sources"], UTM56S, DOMAIN, c, out_dir / "buildings_intact.shp")
    assert calls["n"] == 4 and list(out_dir.iterdir()) == []


def test_ccd_layer_read_back_as_source_keeps_measured_heights(tmp_path):
    f = write_geojson(tmp_path / "b.geojson", [feature([box(0, 0, 10, 10)], height=12.5),
                                               feature([box(30, 0, 10, 10)])])
    c = buildings_config(sources=[{"path": str(f)}])
    out = tmp_path / "first.shp"
    run(c["sources"], UTM56S, DOMAIN, c, out)
    c2 = buildings_config(sources=[{"path": str(out)}],
                          height_model={"storey_height": 3.5, "roof_height": 0.0})
    layer, _, _ = build_buildings(c2["sources"], UTM56S, DOMAIN, c2)
    # the measured height stays measured; the estimated one is re-estimated with the new model
    assert layer.attrs["h_source"].tolist() == ["measured", "estimated"]
    assert layer.attrs["height"][0] == 12.5
    assert layer.attrs["height"][1] == pytest.approx(3.5 * layer.attrs["storeys"][1])
