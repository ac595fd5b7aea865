"""The area -> storeys -> height relation: its rules, its derivation from the measured PLATEAU
buildings, and its error on them."""

import numpy as np
import pytest
import shapely

from scripts.build_buildings import (assemble, assign_heights, buildings_config,
                                     derive_height_model, estimate_storeys, evaluate_height_model,
                                     height_from_storeys, leave_one_out_error)
from scripts.building_readers import read_footprints

PLATEAU = "gis/plateau_yokosuka/52397519_bldg_6697_op.gml"
MODEL = buildings_config()["height_model"]


@pytest.fixture(scope="module")
def plateau(test_data):
    """Footprint areas (m^2, JGD2011 zone IX, EPSG:6677, Yokosuka's zone), heights, storeys."""
    fp = read_footprints(test_data / PLATEAU)
    cand, _ = assemble([fp], "EPSG:6677")
    return shapely.area(cand.geoms), cand.height, cand.storeys


def test_relation_rules():
    m = {**MODEL, "storeys_coef": 1.0, "storeys_exponent": 0.5, "storey_height": 3.0,
         "roof_height": 1.0, "max_storeys": 10}
    # storeys = round(sqrt(area)) clipped to [1, 10]
    assert estimate_storeys([0.1, 2.2, 6.3, 16.0, 1e6], m).tolist() == [1, 1, 3, 4, 10]
    assert height_from_storeys([1, 4], m).tolist() == [4.0, 13.0]
    h, s, src, bad = assign_heights(
        area=[16.0, 16.0, 16.0, 16.0, 16.0],
        height=[np.nan, 20.0, np.nan, 0.2, 7.0],
        storeys=[0, 0, 2, 0, 3], model=m)
    # none -> relation; measured -> kept, storeys from the inverted relation (20-1)/3 = 6.3 -> 6;
    # storeys only -> height from storeys; out of range (0.2 m < 1 m) -> estimated; both -> kept
    assert h.tolist() == [13.0, 20.0, 7.0, 13.0, 7.0]
    assert s.tolist() == [4, 6, 2, 4, 3]
    assert src.tolist() == ["estimated", "measured", "estimated", "estimated", "measured"]
    assert bad.tolist() == [False, False, False, True, False]


def test_derivation_reproduces_the_configured_defaults(plateau):
    area, height, storeys = plateau
    fit = derive_height_model(area, height, storeys)
    assert fit["n_fit"] == 12 and fit["n_measured"] == 14
    # the schema's defaults are these numbers rounded to 4 significant digits
    for key in ("storeys_coef", "storeys_exponent", "storey_height", "roof_height"):
        assert fit[key] == pytest.approx(MODEL[key], rel=1e-3), key


def test_estimate_error_on_measured_plateau_buildings(plateau):
    """The area-only estimate against the 14 measured heights (3.2-13.9 m, mean 8.0 m).

    Bounds: in sample (the relation is fitted to these buildings) the mean absolute error must
    stay below 2.0 m (25% of the mean height) and no building may be off by more than 4.5 m
    (about one and a half storeys); out of sample (leave one out) below 3.0 m. The fit gives
    1.92 m / 4.31 m / 2.60 m. A constant median height would give 2.08 m in sample: with 14
    buildings, area predicts height only weakly, which the docs of `height_model` say.
    """
    area, height, storeys = plateau
    assert height.min() == 3.2 and height.max() == 13.9
    ev = evaluate_height_model(area, height, MODEL)
    assert ev["n"] == 14
    assert ev["mae"] < 2.0 and ev["max"] < 4.5 and abs(ev["bias"]) < 0.5
    const_mae = np.abs(height - np.median(height)).mean()
    assert ev["mae"] < const_mae
    loo = leave_one_out_error(area, height, storeys, MODEL)
    assert loo["n"] == 14 and loo["mae"] < 3.0


def test_storeys_to_height_part_fits_within_a_storey(plateau):
    """Where storeys are known, height = roof + storey_height * storeys: the least-squares
    line's residuals on the 12 units must stay within 2 storey heights and average < 1.5 m."""
    area, height, storeys = plateau
    ok = storeys > 0
    res = height_from_storeys(storeys[ok], MODEL) - height[ok]
    assert np.abs(res).mean() < 1.5 and np.abs(res).max() < 2 * MODEL["storey_height"]
    assert abs(res.mean()) < 1e-2   # least squares with an intercept: zero mean residual


def test_derivation_needs_enough_buildings():
    with pytest.raises(ValueError, match="at least 3 buildings"):
        derive_height_model([10, 20], [3.0, 6.0], [1, 2])
