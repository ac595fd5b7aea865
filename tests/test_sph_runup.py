"""The beach flume of the run-up validation (solvers/sph/cases.beach_flume_2d) and its shoreline
measure (scripts/validate_runup.py)."""

import math

import numpy as np
import pytest

from scripts.validate_runup import breaking_limit, runup_law, shoreline_tip
from solvers.sph import cases


def test_plane_beach_particles_lie_parallel_to_the_slope():
    d, dx, cot = 0.2, 0.01, 19.85
    a, at = cases.beach_flume_2d(depth=d, dx=dx, slope_cot=cot)
    x_toe = at["beach_toe_x"]
    assert at["beach"] == "plane" and at["shoreline_x"] == pytest.approx(x_toe + cot * d)
    n = np.array([-1.0, cot]) / math.hypot(1.0, cot)
    b = (a["kind"] == 1) & (a["x"] > x_toe) & (a["x"] < at["interior_max"][0])
    assert b.sum() > 3 * 590         # 3 layers along 1.5 d cot(beta)
    # every one's wall point lies on the plane, (m + 1/2) dx along its normal
    px, pz = a["x"][b] + a["wall_x"][b], a["z"][b] + a["wall_z"][b]
    assert np.allclose(pz, (px - x_toe) / cot, atol=1e-12)
    depth = np.hypot(a["wall_x"][b], a["wall_z"][b]) / dx
    assert set(np.round(depth, 9)) == {0.5, 1.5, 2.5}
    assert np.allclose(np.column_stack([a["wall_x"][b], a["wall_z"][b]]) / (depth[:, None] * dx), n)
    # the first layer carries the face (dx along the normal, per unit width); the others none
    first = np.isclose(depth, 0.5)
    assert np.allclose(a["area_x"][b][first], dx * n[0]) and np.allclose(a["area_z"][b][first], dx * n[1])
    assert np.all(a["area_x"][b][~first] == 0) and np.all(a["area_z"][b][~first] == 0)
    # no lattice floor under the beach, fluid at least dx/2 above the plane, still level d
    assert not np.any(b & (np.abs(a["z"] + 0.5 * dx) < 1e-12) & (a["x"] > x_toe + dx))
    f = a["kind"] == 0
    beyond = f & (a["x"] > x_toe)
    above = (a["z"][beyond] - (a["x"][beyond] - x_toe) / cot) * cot / math.hypot(1.0, cot)
    assert above.min() >= 0.5 * dx * (1 - 1e-9)
    assert a["z"][f].max() == pytest.approx(d - 0.5 * dx)
    # the water ends where its top layer meets the plane dx/2 above it
    assert a["x"][f].max() == pytest.approx(x_toe + cot * (d - 0.5 * dx - 0.5 * dx / (n[1])), abs=dx)


def test_terraced_beach_mirrors_its_ghosts_across_the_slope():
    d, dx, cot = 0.2, 0.01, 19.85
    a, at = cases.beach_flume_2d(depth=d, dx=dx, slope_cot=cot, terraced=True)
    x_toe = at["beach_toe_x"]
    n = np.array([-1.0, cot]) / math.hypot(1.0, cot)
    b = (a["kind"] == 1) & (a["x"] > x_toe + dx) & (a["x"] < at["interior_max"][0] - 3 * dx)
    w = np.column_stack([a["wall_x"][b], a["wall_z"][b]])
    assert np.allclose(w / np.linalg.norm(w, axis=1)[:, None], n)
    # each column's top (its top particle + dx/2) is the lattice face nearest the plane
    xs = np.unique(a["x"][b])
    tops = np.array([a["z"][b][a["x"][b] == x].max() + 0.5 * dx for x in xs])
    assert np.all(np.abs(tops - (xs - x_toe) / cot) <= 0.5 * dx + 1e-12)


def test_beach_sizes_are_checked():
    with pytest.raises(ValueError, match="not a whole number of spacings"):
        cases.beach_flume_2d(depth=0.205, dx=0.01)
    with pytest.raises(ValueError, match="must be positive"):
        cases.beach_flume_2d(depth=0.2, dx=0.01, slope_cot=0)


def test_shoreline_is_the_tip_of_the_water_body_not_its_splash():
    dx = 0.01
    body = np.arange(0.0, 2.0, 0.3 * dx)            # dense water, then a film dx apart
    film = 2.0 + dx * np.arange(1, 11)
    splash = np.array([2.1 + 3 * dx, 2.3])
    x = np.concatenate([body, film, splash])
    assert shoreline_tip(x, 1.0, dx) == pytest.approx(2.1)
    assert shoreline_tip(np.concatenate([body, film]), 1.0, dx) == pytest.approx(2.1)
    assert math.isnan(shoreline_tip(body, 5.0, dx))


def test_runup_law_and_breaking_limit():
    # Synolakis (1987): R/d = 2.831 sqrt(cot beta) (H/d)^(5/4); breaking above 0.818 cot^(-10/9)
    assert runup_law(0.0185) == pytest.approx(2.831 * math.sqrt(19.85) * 0.0185 ** 1.25)
    assert runup_law(0.0185) == pytest.approx(0.0861, abs=5e-5)
    assert breaking_limit() == pytest.approx(0.0296, abs=5e-5)


def test_runup_validation_end_to_end_still_shoreline_before_the_wave(tmp_path):
    """The validation's whole path (particle file, inflow, frames, shoreline, metrics, figure) on a
    coarse beach (d/dx = 10) for the first 1.5 s, before the wave's front (1 % of H at the line at
    t = 0, crest 2.9 s later) reaches the shoreline: the shoreline stays within 0.05 d in height of
    its start (the still film's tip moves a few spacings along the beach)."""
    import json

    from scripts import validate_runup

    out = tmp_path / "runup"
    assert validate_runup.main(["--out", str(out), "--resolution", "10", "--heights", "0.028",
                                "--variant", "default", "--end-time", "1.5"]) == 0
    m = json.loads((out / "metrics.json").read_text())["default"]["0.028"]
    assert m["status"] == "completed" and (out / "runup.png").stat().st_size > 10_000
    assert len(m["t"]) > 20 and max(abs(r) for r in m["R_over_d_t"]) < 0.05
    assert abs(m["mass_balance_rel"]) < 1e-9
    with pytest.raises(SystemExit):
        validate_runup.main(["--out", str(out), "--heights", "0.04"])   # a breaking wave
