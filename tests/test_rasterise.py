"""Arrow (v): the numba scanline fill against shapely's cell-centre-in-polygon test, cell for cell."""

from pathlib import Path

import numpy as np
import pytest
import shapely
from shapely import affinity
from shapely.geometry import MultiPolygon, Polygon, box

from ccd import BuildingLayer, CCDError, GridSpec, read_grid, resolve_crs, write_buildings, write_grid
from scripts.rasterise_buildings import rasterise_buildings, rasterise_layer, rasterise_polygons

ROOT = Path(__file__).resolve().parent.parent
HOUSES = sorted((ROOT / "data" / "merewether" / "houses").glob("*.csv"))
X0, Y0 = 382250.0, 6354265.0          # the Merewether domain's south-west vertex (config.yaml)


def reference(poly, x, y):
    """Shapely's cell-centre-in-polygon test, with centres exactly on the boundary decided by the
    documented half-open rule: such a centre is in when the centre displaced by (+e, +d), d << e,
    is in. Evaluated in the grid's local frame (the shift is exact for these coordinates, Sterbenz),
    where e = 1e-6 m and d = 1e-9 m are far above rounding (~1e-13 m) and far below any feature."""
    X, Y = np.meshgrid(x, y)
    inside = shapely.contains_xy(poly, X, Y)
    on_edge = shapely.intersects_xy(poly, X, Y) & ~inside
    if on_edge.any():
        local = affinity.translate(poly, -x[0], -y[0])
        Xl, Yl = np.meshgrid(x - x[0], y - y[0])
        shifted = shapely.contains_xy(local, Xl + 1e-6, Yl + 1e-9)
        inside = inside | (on_edge & shifted)
    return inside, int(on_edge.sum())


def largest(g):
    if isinstance(g, MultiPolygon):
        g = max(g.geoms, key=lambda p: p.area)
    return g if isinstance(g, Polygon) and g.is_valid and not g.is_empty else None


def star(rng, cx, cy, r_mean, n, jitter):
    ang = np.sort(rng.uniform(0, 2 * np.pi, n))
    r = r_mean * (1 + jitter * rng.uniform(-1, 1, n))
    return largest(shapely.make_valid(Polygon(np.column_stack([cx + r * np.cos(ang), cy + r * np.sin(ang)]))))


def random_polygons(rng, n, xmin, ymin, w, h, dx):
    """``n`` polygons of every kind the issue names, inside and across the edges of a w x h box."""
    kinds = ("convex", "concave", "holes", "rotated", "thin", "tiny", "edge")
    out = []
    while len(out) < n:
        kind = kinds[len(out) % len(kinds)]
        cx, cy = xmin + rng.uniform(0, w), ymin + rng.uniform(0, h)
        size = rng.uniform(1.5, 10) * dx
        if kind == "convex":
            p = shapely.MultiPoint(np.column_stack([cx + size * rng.uniform(-1, 1, 8),
                                                    cy + size * rng.uniform(-1, 1, 8)])).convex_hull
        elif kind == "concave":
            p = star(rng, cx, cy, size, int(rng.integers(5, 14)), 0.6)
        elif kind == "holes":
            outer = star(rng, cx, cy, size * 1.5, 12, 0.2)
            holes = [h for h in (star(rng, cx + rng.uniform(-.4, .4) * size, cy + rng.uniform(-.4, .4) * size,
                          size * rng.uniform(0.15, 0.35), 6, 0.3) for _ in range(2)) if h is not None]
            p = outer.difference(shapely.union_all(holes))
        elif kind == "rotated":
            p = affinity.rotate(box(cx - size, cy - size / 3, cx + size, cy + size / 3),
                                rng.uniform(0, 180), origin=(cx, cy))
        elif kind == "thin":
            t = rng.uniform(0.05, 0.8) * dx
            p = affinity.rotate(box(cx - size * 2, cy - t / 2, cx + size * 2, cy + t / 2),
                                rng.uniform(0, 180), origin=(cx, cy))
        elif kind == "tiny":
            s = rng.uniform(0.1, 0.9) * dx
            p = affinity.rotate(box(cx, cy, cx + s, cy + s * rng.uniform(0.3, 1)),
                                rng.uniform(0, 90), origin=(cx, cy))
        else:  # across the grid edge (and beyond a corner sometimes)
            ex = xmin + rng.choice([0.0, w]) + rng.uniform(-0.5, 0.5) * size
            p = star(rng, ex, cy, size * 2, 9, 0.4)
        p = largest(p) if p is not None else None
        if p is not None:
            out.append(p)
    return out


def test_scanline_equals_shapely_on_2000_random_polygons():
    rng = np.random.default_rng(20240601)
    n_total = mismatched = n_cells = n_ties = 0
    counts = {}
    for trial, dx in enumerate((1.0, 0.5, 2.0, 0.3)):
        # Grids with an offset, UTM-like origin; the polygons also poke out of the grid.
        x0 = X0 + rng.uniform(0, 100)
        y0 = Y0 + rng.uniform(0, 100)
        spec = GridSpec(x0, y0, dx, 48, 36)
        x, y = spec.x, spec.y
        polys = random_polygons(rng, 500, x0, y0, x[-1] - x0, y[-1] - y0, dx)
        for k, poly in enumerate(polys):
            raster, written = rasterise_polygons([poly], x, y)
            ref, ties = reference(poly, x, y)
            got = raster == 0
            n_ties += ties
            n_cells += int(ref.sum())
            if not np.array_equal(got, ref):
                mismatched += 1
            assert written[0] == got.sum()
            kind = ("convex", "concave", "holes", "rotated", "thin", "tiny", "edge")[k % 7]
            counts[kind] = counts.get(kind, 0) + 1
        n_total += len(polys)
    assert n_total >= 2000
    assert mismatched == 0, f"{mismatched} of {n_total} polygons differ from shapely"
    assert n_cells > 50_000 and min(counts.values()) >= 250, (n_cells, counts)


def test_centres_exactly_on_edges_and_vertices_follow_the_half_open_rule():
    x = np.arange(0.0, 20.0)
    y = np.arange(0.0, 16.0)
    cases = [box(2, 3, 7, 9),                                     # edges through centres
             Polygon([(10, 2), (14, 6), (10, 10), (6, 6)]),       # diamond: vertices on centres
             Polygon([(1, 10), (9, 12), (5, 15)]),                # vertices on centres, sloped edges
             Polygon([(12, 9), (18, 9), (18, 15), (12, 15)], [[(14, 11), (16, 11), (16, 13), (14, 13)]])]
    total_ties = 0
    for poly in cases:
        raster, _ = rasterise_polygons([poly], x, y)
        ref, ties = reference(poly, x, y)
        total_ties += ties
        assert np.array_equal(raster == 0, ref), poly.wkt
    assert total_ties > 40                    # the test really exercises ties
    # West and south edges in, east and north edges out: box(2,3,7,9) covers x 2..6, y 3..8.
    r, _ = rasterise_polygons([box(2, 3, 7, 9)], x, y)
    assert (r == 0).sum() == 5 * 6 and r[3, 2] == 0 and r[9, 2] == -1 and r[3, 7] == -1


def test_buildings_sharing_an_edge_partition_the_centres():
    x = np.arange(0.0, 12.0)
    y = np.arange(0.0, 12.0)
    a, b = Polygon([(1, 1), (6, 1), (4, 10), (1, 10)]), Polygon([(6, 1), (11, 1), (11, 10), (4, 10)])
    both, _ = rasterise_polygons([a, b], x, y)
    union, _ = rasterise_polygons([a.union(b)], x, y)
    ra, _ = rasterise_polygons([a], x, y)
    rb, _ = rasterise_polygons([b], x, y)
    assert not np.any((ra == 0) & (rb == 0))                       # no centre claimed twice
    assert np.array_equal((ra == 0) | (rb == 0), union == 0)       # none lost on the shared edge
    assert np.array_equal(both >= 0, union == 0)


def read_house(path):
    xy = np.loadtxt(path, delimiter=",")
    return shapely.make_valid(Polygon(xy)) if not Polygon(xy).is_valid else Polygon(xy)


@pytest.mark.parametrize("dx", [1.0, 0.5])
def test_real_merewether_footprints_cell_for_cell(dx):
    assert len(HOUSES) == 60
    spec = GridSpec.from_bounds(X0, Y0, 382570.0, 6354680.0, dx)
    x, y = spec.x, spec.y
    ties = 0
    for path in HOUSES:
        poly = largest(read_house(path))
        raster, _ = rasterise_polygons([poly], x, y)
        # shapely on a window around the footprint (the whole grid is slow); nothing outside it.
        bx0, by0, bx1, by1 = poly.bounds
        i0, i1 = np.searchsorted(x, bx0) - 2, np.searchsorted(x, bx1) + 2
        j0, j1 = np.searchsorted(y, by0) - 2, np.searchsorted(y, by1) + 2
        ref, t = reference(poly, x[i0:i1], y[j0:j1])
        ties += t
        assert np.array_equal(raster[j0:j1, i0:i1] == 0, ref), path.name
        assert (raster == 0).sum() == ref.sum()
        # Area from the raster within one cell-row of perimeter of the polygon's area.
        assert abs((raster == 0).sum() * dx * dx - poly.area) <= poly.length * dx, path.name
    assert ties > 0          # integer-metre footprints put centres exactly on edges


def test_raster_area_within_one_cell_row_of_perimeter_on_random_polygons():
    rng = np.random.default_rng(7)
    spec = GridSpec(X0 + 0.37, Y0 + 0.81, 1.0, 60, 60)
    polys = random_polygons(rng, 500, spec.x0, spec.y0, 59, 59, 1.0)
    inside = box(*spec.bounds)
    tested = 0
    for poly in polys:
        # The bound is for footprints of at least a cell; smaller ones are the small-footprint
        # policy's business (one cell or none, an error up to one cell area by construction).
        if not inside.contains(poly) or poly.area < 1.0:
            continue
        tested += 1
        raster, _ = rasterise_polygons([poly], spec.x, spec.y)
        assert abs((raster == 0).sum() - poly.area) <= poly.length * 1.0, poly.wkt
    assert tested > 200


def _layer(polys, heights, bids=None):
    n = len(polys)
    bids = np.arange(1, n + 1) if bids is None else np.asarray(bids)
    return BuildingLayer(list(polys), {
        "bid": bids, "src_id": np.array([f"s{b}" for b in bids], object),
        "area": np.array([p.area for p in polys]), "height": np.asarray(heights, float),
        "storeys": np.ones(n, int), "h_source": np.array(["measured"] * n, object),
        "type": np.array([""] * n, object)}, resolve_crs("EPSG:32756"))


def test_overlap_taller_wins_and_small_footprint_policy():
    spec = GridSpec(0.0, 0.0, 1.0, 20, 20)
    low, tall = box(2.5, 2.5, 10.5, 10.5), box(6.5, 6.5, 14.5, 14.5)
    tiny = box(16.2, 16.2, 16.7, 16.6)                       # no centre inside
    away = box(40, 40, 50, 50)                               # off the grid altogether
    layer = _layer([low, tall, tiny, away], [3.0, 9.0, 4.0, 5.0], bids=[10, 20, 30, 40])
    bid, h, st = rasterise_layer(layer, spec, "drop")
    assert bid[8, 8] == 20 and h[8, 8] == 9.0 and bid[3, 3] == 10 and h[3, 3] == 3.0
    assert not np.any(bid == 30) and st["smaller_than_cell"] == 1 and st["absent"] == 2
    assert st["off_grid"] == 1
    bid, h, st = rasterise_layer(layer, spec, "keep_one_cell")
    assert np.argwhere(bid == 30).tolist() == [[16, 16]] and h[16, 16] == 4.0
    assert st["kept_one_cell"] == 1 and st["absent"] == 1 and not np.any(bid == 40)
    # Equal heights: the smaller bid wins.
    bid, _, _ = rasterise_layer(_layer([low, tall], [5.0, 5.0], bids=[7, 3]), spec, "drop")
    assert bid[8, 8] == 3
    with pytest.raises(CCDError, match="small_footprints"):
        rasterise_layer(layer, spec, "keep")
    with pytest.raises(CCDError, match="bid=2"):
        rasterise_layer(_layer([low, tall], [5.0, np.nan]), spec, "drop")


def test_rule_function_writes_the_three_layers_on_the_elevation_grid(tmp_path):
    spec = GridSpec(X0, Y0, 1.0, 30, 25)
    elev = (10 + 0.1 * spec.x[None, :] - X0 * 0.1 + 0 * spec.y[:, None]).astype(np.float32)
    write_grid(tmp_path / "elevation.nc", spec, {"elevation": elev}, "EPSG:32756", history="test elev")
    polys = [box(X0 + 3.2, Y0 + 4.1, X0 + 12.6, Y0 + 11.3),
             affinity.rotate(box(X0 + 15, Y0 + 5, X0 + 25, Y0 + 9), 30)]
    write_buildings(tmp_path / "b.shp", _layer(polys, [6.0, 12.5], bids=[5, 8]), history="test shp")
    stats = rasterise_buildings(tmp_path / "b.shp", tmp_path / "elevation.nc", tmp_path / "out.nc",
                                small_footprints="drop", case="intact")
    ds = read_grid(tmp_path / "out.nc", ["building_id", "building_height", "surface"])
    assert ds.attrs["grid_spec"] == spec
    assert ds["building_id"].dtype == np.int32 and ds.attrs["case"] == "intact"
    bid = ds["building_id"].values
    X, Y = np.meshgrid(spec.x, spec.y)
    for b, p, h in ((5, polys[0], 6.0), (8, polys[1], 12.5)):
        assert np.array_equal(bid == b, shapely.contains_xy(p, X, Y))
        assert np.all(ds["building_height"].values[bid == b] == h)
    np.testing.assert_allclose(ds["surface"].values, elev + ds["building_height"].values, rtol=0, atol=0)
    assert "test elev" in ds.attrs["history"] and "rasterise_buildings" in ds.attrs["history"]
    assert stats["rasterised"] == 2
    # A building layer in another CRS is refused with the file named.
    other = _layer(polys, [6.0, 12.5])
    other.crs = resolve_crs("EPSG:32755")
    write_buildings(tmp_path / "c.shp", other)
    with pytest.raises(CCDError, match=r"c\.shp.*CRS"):
        rasterise_buildings(tmp_path / "c.shp", tmp_path / "elevation.nc", tmp_path / "o2.nc")
    assert not (tmp_path / "o2.nc").exists()
