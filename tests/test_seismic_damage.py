"""Arrow (iv): drift > r0 -> collapsed shape in a new CCD layer; summary CSV; bad input."""

import csv
import hashlib

import numpy as np
import pytest
from pyproj import CRS
from shapely.geometry import Polygon, box

from ccd.errors import CCDError
from ccd.shape import BuildingLayer, read_buildings, write_buildings
from scripts.apply_damage import apply_damage, damage_settings, run
from scripts.build_ocm_models import build_models, footprint_rectangle
from solvers.ocm.run import run as run_sra

CRS_ = CRS.from_epsg(32756)


def layer(heights=(9.0, 6.0, 3.5), storeys=(3, 2, 1)):
    geoms = [box(0, 0, 20, 10), Polygon([(40, 0), (52, 4), (48, 16), (36, 12)]), box(70, 0, 78, 6)]
    n = len(geoms)
    attrs = {"bid": np.arange(1, n + 1), "src_id": np.array([f"s{i}" for i in range(n)], object),
             "area": np.array([g.area for g in geoms]), "height": np.array(heights, float),
             "storeys": np.array(storeys), "h_source": np.array(["measured"] * n, object),
             "type": np.array([""] * n, object)}
    return BuildingLayer(geoms, attrs, CRS_)


def resp(drifts):
    return {b: {"drift_max": d, "roof_drift_max": 0.5 * d, "drift_max_x": d, "drift_max_y": 0.3 * d,
                "T1_x": 0.3, "T1_y": 0.3, "t_peak": 1.0, "failures": 0}
            for b, d in zip((1, 2, 3), drifts)}


def test_collapse_rule_geometry_and_attributes():
    lay = layer()
    out, rows = apply_damage(lay, resp([0.05, 0.02, 0.001]), {})
    # r0 = 1/50: 0.05 collapses; exactly 0.02 does not (r > r0); 0.001 does not
    assert out.attrs["collapsed"].tolist() == [True, False, False]
    g0, g1 = lay.geometries[0], out.geometries[0]
    assert g1.area == pytest.approx(2.25 * g0.area)  # 3/2 in both directions
    assert g1.centroid.distance(g0.centroid) < 1e-9
    assert g1.bounds == pytest.approx((-5.0, -2.5, 25.0, 12.5))
    assert out.attrs["height"][0] == pytest.approx(9.0 / 4)
    assert out.attrs["area"][0] == pytest.approx(2.25 * 200.0)
    assert out.geometries[1].equals(lay.geometries[1]) and out.attrs["height"][1] == 6.0
    assert lay.attrs["height"][0] == 9.0  # the input layer object is not modified
    assert rows[0]["collapsed"] and rows[0]["height_after"] == pytest.approx(2.25)
    assert out.attrs["drift_max"].tolist() == [0.05, 0.02, 0.001]


def test_settings_measure_and_factors():
    lay = layer()
    out, _ = apply_damage(lay, resp([0.05, 0.03, 0.001]),
                          {"measure": "roof", "height_factor": 0.5, "footprint_factor": 2.0})
    # roof drift = half of the inter-storey value here: 0.025 > 0.02, 0.015 not
    assert out.attrs["collapsed"].tolist() == [True, False, False]
    assert out.geometries[0].area == pytest.approx(4 * 200.0)
    assert out.attrs["height"][0] == pytest.approx(4.5)
    with pytest.raises(CCDError, match="unknown keys"):
        damage_settings({"treshold": 0.1})
    with pytest.raises(CCDError, match="measure"):
        damage_settings({"measure": "storey"})


def test_missing_building_in_response_is_an_error():
    with pytest.raises(CCDError, match=r"bid=\[3\]"):
        apply_damage(layer(), {k: v for k, v in resp([0.1, 0.1, 0.1]).items() if k != 3}, {},
                     source="buildings_intact.shp")


def test_rectangle_of_a_rotated_footprint():
    poly = Polygon([(40, 0), (52, 4), (48, 16), (36, 12)])  # 12.65 x 12.65 rotated square-ish
    cx, cy, lx, ly, ang = footprint_rectangle(poly)
    assert (cx, cy) == pytest.approx((44.0, 8.0))
    assert lx >= ly and lx * ly == pytest.approx(poly.area, rel=1e-9)
    assert abs(ang) <= np.pi / 2
    long = footprint_rectangle(Polygon([(0, 0), (30, 30), (28, 32), (-2, 2)]))
    assert long[4] == pytest.approx(np.pi / 4) and long[2] == pytest.approx(30 * 2 ** 0.5)


def test_end_to_end_arrows_iii_sra_iv(tmp_path, root):
    intact = tmp_path / "ccd" / "buildings_intact.shp"
    write_buildings(intact, layer(), history="test layer")
    digest = hashlib.sha256(intact.read_bytes() + intact.with_suffix(".dbf").read_bytes()).hexdigest()
    models = tmp_path / "models.nc"
    s = build_models(intact, models, {"floor_weight": 12e3})
    assert s["buildings"] == 3 and s["storeys_max"] == 3
    knet = root / "tests" / "data" / "ground_motion" / "knet"
    response = tmp_path / "response.nc"
    run_sra(models, [knet / "AOM0051801241951.EW", knet / "AOM0051801241951.NS"], response,
            scale_pga=12.0, duration=40.0)
    damaged = tmp_path / "ccd" / "buildings_damaged.shp"
    summary = tmp_path / "damage.csv"
    out = run(intact, response, damaged, summary, {"drift_threshold": 0.005})
    lay = read_buildings(damaged)
    assert "drift_max" in lay.attrs and "collapsed" in lay.attrs
    assert out["collapsed"] == int(lay.attrs["collapsed"].sum()) >= 1
    rows = list(csv.DictReader(summary.open()))
    assert [int(r["bid"]) for r in rows] == [1, 2, 3]
    assert all(float(r["drift_max"]) > 0 for r in rows)
    # the intact layer is untouched
    assert hashlib.sha256(intact.read_bytes() +
                          intact.with_suffix(".dbf").read_bytes()).hexdigest() == digest
    with pytest.raises(CCDError, match="overwrite the intact"):
        run(intact, response, intact, summary, {})


def test_height_zero_building_stops_arrow_iii(tmp_path):
    bad = tmp_path / "bad.shp"
    write_buildings(bad, layer(heights=(9.0, 0.0, 3.5)))
    with pytest.raises(CCDError, match=r"bad\.shp, bid=2: height 0\.0 m is not > 0"):
        build_models(bad, tmp_path / "m.nc", {})
    assert not (tmp_path / "m.nc").exists()
