"""Figures of the tsunami results (scripts/plot_flow.py, plot_inundation.py, animate_flow.py,
build_report_tables.py) on a small synthetic city.

Inputs are written by the project's own writers: frames by the solver's FrameWriter
(solvers/sph/output.py), GRID files by ccd.write_grid, layers by ccd.write_buildings, the difference
by scripts/compare_cases.py, Table 3.1 by scripts/build_particles.write_counts. Images are checked for
size, dimensions and content (many colours, not one flat colour), and the choices the scripts make
(times, windows, frames) against the numbers they must give.
"""

import csv
import html
from types import SimpleNamespace

import numpy as np
import pytest
from PIL import Image
from shapely.geometry import box

from ccd import BuildingLayer, CCDError, GridSpec, resolve_crs, write_buildings, write_grid
from scripts.animate_flow import animate_flow, pick_frames
from scripts.build_report_tables import csv_table, particle_table, read_counts, table_settings
from scripts.build_particles import write_counts
from scripts.compare_cases import compare_cases
from scripts.extract_gauges import CSV_COLUMNS
from scripts.plot_flow import (Window, choose_times, closeup_window, common_times, crop_to_content,
                               frame_index, plot_flow, speed_limit)
from scripts.plot_inundation import plot_difference, plot_gauges, plot_maps, read_gauges_csv
from solvers.sph.output import FrameWriter

CRS = "EPSG:32756"
X0, Y0 = 1000.0, 2000.0
SPEC = GridSpec(X0, Y0, 1.0, 61, 41)      # 60 m x 40 m
S = 2.0                                   # particle spacing (m)
TIMES = (0.0, 1.0, 2.0, 3.0, 4.0)         # frame times (s)


# ------------------------------------------------------------------------------------ synthetic city

def write_frames(out, times, front0, speed, vy=-3.0):
    """A block of water (3 layers of S) on the north side whose southern front moves south at
    ``speed`` m/s; particle velocities (0, vy, 0) scaled by depth. Written with the solver's writer."""
    fw = FrameWriter(out, vtk=False)
    for k, t in enumerate(times):
        front = front0 - speed * t
        xs = np.arange(X0 + 1, X0 + 60, S)
        ys = np.arange(front, Y0 + 40, S)
        zs = S * (np.arange(3) + 1)
        x, y, z = (a.ravel() for a in np.meshgrid(xs, ys, zs, indexing="ij"))
        n = x.size
        vyv = np.full(n, vy) * (1 + 0.3 * (z / zs.max()))
        st = SimpleNamespace(kind=np.zeros(n, np.int8), halo=np.zeros(n, np.int8), pid=np.arange(n),
                             x=x, y=y, z=z, vx=np.zeros(n), vy=vyv, vz=np.zeros(n), rho=np.full(n, 1000.0),
                             mass=np.full(n, 1000.0 * S ** 3))
        sim = SimpleNamespace(state=st, t=float(t), step_count=k, dim=3, dx=S, h=1.3 * S, rho0=1000.0,
                              c0=40.0, pressure=lambda st=st: np.zeros(st.x.size))
        fw.write(sim, k)
    return out / "frames"


def layer(polys, heights, collapsed=None):
    n = len(polys)
    attrs = {"bid": np.arange(1, n + 1), "src_id": np.array([f"b{i}" for i in range(n)], object),
             "area": np.array([p.area for p in polys]), "height": np.asarray(heights, float),
             "storeys": np.ones(n, int), "h_source": np.array(["measured"] * n, object),
             "type": np.array([""] * n, object)}
    if collapsed is not None:
        attrs["drift_max"] = np.where(collapsed, 0.03, 0.004)
        attrs["collapsed"] = np.asarray(collapsed, bool)
    return BuildingLayer(list(polys), attrs, resolve_crs(CRS))


@pytest.fixture(scope="module")
def city(tmp_path_factory):
    d = tmp_path_factory.mktemp("city")
    yy, xx = np.meshgrid(SPEC.y - Y0, SPEC.x - X0, indexing="ij")
    elev = 0.05 * (40 - yy) + 0.3 * np.sin(xx / 7.0)          # rising to the south, some relief
    ep = write_grid(d / "elevation.nc", SPEC, {"elevation": elev}, CRS, history="test")
    blds = [box(1008, 2012, 1016, 2018), box(1026, 2010, 1034, 2020), box(1044, 2014, 1050, 2019)]
    intact = write_buildings(d / "buildings_intact.shp", layer(blds, [6.0, 9.0, 4.0]))
    # the middle building collapses: a quarter of the height, footprint x 1.5 about the centroid
    dam = [blds[0], box(1024, 2007.5, 1036, 2022.5), blds[2]]
    damaged = write_buildings(d / "buildings_damaged.shp",
                              layer(dam, [6.0, 2.25, 4.0], collapsed=[False, True, False]))
    fi = write_frames(d / "sph_intact", TIMES, front0=2030.0, speed=2.0)
    # the damaged run: frames at times a hair off (adaptive steps) and one extra frame
    fd = write_frames(d / "sph_damaged", [t + 2e-4 for t in TIMES] + [5.0], front0=2030.0, speed=2.5)
    # inundation layers: depth where the water went, faster and deeper in the damaged case
    reached = {"intact": 2030.0 - 2.0 * 4, "damaged": 2030.0 - 2.5 * 4}
    grids = {}
    for case, y_front in reached.items():
        wet = (yy + Y0) >= y_front
        depth = np.where(wet, 6.0 + 0.05 * (yy - 10), 0.0)
        speed = np.where(wet, 3.0 + (case == "damaged") + 0.02 * xx, 0.0)
        arrival = np.where(wet, np.clip((2030.0 - (yy + Y0)) / (2.0 if case == "intact" else 2.5), 0, None),
                           np.nan)
        grids[case] = write_grid(d / f"inundation_{case}.nc", SPEC,
                                 {"max_depth": depth, "max_speed": speed, "arrival_time": arrival,
                                  "max_momentum_flux": depth * speed ** 2},
                                 CRS, history="test")
    diff = compare_cases(grids["intact"], grids["damaged"], d / "inundation_difference.nc")
    gauges = {}
    for case, amp in (("intact", 1.0), ("damaged", 1.4)):
        p = d / f"gauges_{case}.csv"
        with open(p, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(CSV_COLUMNS)
            for name, gx, gy, t0 in (("g1", 1020.0, 2025.0, 1.0), ("g2", 1040.0, 2015.0, 2.5)):
                for t in TIMES:
                    dep = amp * max(0.0, t - t0)
                    w.writerow([name, gx, gy, t, dep, 2.0 * dep])
        gauges[case] = p
    counts = {}
    for case, nb in (("intact", 5000), ("damaged", 4900)):
        counts[case] = d / f"particle_counts_{case}.csv"
        write_counts(counts[case], {("fluid", "all"): 1234, ("boundary", "ground"): nb - 900,
                                    ("boundary", "wall"): 600, ("boundary", "roof"): 300,
                                    ("boundary", "side_wall"): 0, ("boundary", "all"): nb}, case)
    return SimpleNamespace(dir=d, elevation=ep, buildings={"intact": intact, "damaged": damaged},
                           frames={"intact": fi, "damaged": fd}, grids=grids, diff=d / "inundation_difference.nc",
                           diff_info=diff, gauges=gauges, counts=counts)


def check_image(path, min_w=300, min_h=200, min_bytes=10_000, min_colours=50):
    """A non-trivial picture: big enough, many colours, not one flat colour."""
    assert path.exists() and path.stat().st_size >= min_bytes, path
    with Image.open(path) as im:
        w, h = im.size
        a = np.asarray(im.convert("RGB"))
    assert w >= min_w and h >= min_h, (w, h)
    colours = np.unique(a.reshape(-1, 3), axis=0).shape[0]
    assert colours >= min_colours, colours
    assert a.std() > 10
    return a


# ------------------------------------------------------------------------------------ flow snapshots

def test_times_common_to_both_runs(city):
    """The damaged frames sit 0.2 ms off the intact ones (within the 1 ms match) and have one more
    frame at 5 s: the common times are the intact times; 3 spread times over 0..4 s are 4/3, 8/3, 4 s
    snapped to the nearest frames, i.e. 1, 3, 4 s."""
    idx = [frame_index(city.frames["intact"]), frame_index(city.frames["damaged"])]
    assert [t for t, _ in idx[1]] == pytest.approx([t + 2e-4 for t in TIMES] + [5.0])
    common = common_times(idx)
    assert common == pytest.approx(list(TIMES))
    assert choose_times(common, 3) == pytest.approx([1.0, 3.0, 4.0])
    assert choose_times(common, 10) == pytest.approx(list(TIMES))
    assert choose_times(common, 3, requested=[2.0, 4.0005]) == pytest.approx([2.0, 4.0])
    with pytest.raises(CCDError, match=r"no frame of both runs at t = 5.0 s.*0, 1, 2, 3, 4"):
        choose_times(common, 3, requested=[5.0])
    with pytest.raises(CCDError, match="no frame time in common"):
        choose_times([], 3)


def test_frame_index_rejects_missing_frames(tmp_path):
    with pytest.raises(CCDError, match="does not exist"):
        frame_index(tmp_path / "nothing")
    (tmp_path / "frames").mkdir()
    with pytest.raises(CCDError, match="no frame_"):
        frame_index(tmp_path)


def test_speed_limit_ignores_a_few_splashes():
    """99.5th percentile: 1000 particles at 0..5 m/s and 2 splashes at 40 m/s give ~5, not 40."""
    f = {"speed": np.concatenate([np.linspace(0, 5, 1000), [40.0, 40.0]])}
    v = speed_limit([f])
    assert 4.9 <= v <= 5.1
    assert speed_limit([{"speed": np.zeros(0)}]) == 1.0


def test_closeup_window_on_the_collapsed_building_the_water_reaches(city):
    """Default centre: the centroid (1030, 2015) of the collapsed building; a square of a fifth of
    the shorter side (8 m) but at least 10 m half width; shifted inside the grid near an edge."""
    from ccd import read_buildings

    layers = [read_buildings(city.buildings["damaged"]), read_buildings(city.buildings["intact"])]
    fluid = [{"x": np.array([1030.0]), "y": np.array([2023.5])}]      # 1 m north of its footprint
    w = closeup_window(SPEC, layers, fluid=fluid, dx=S)
    assert (w.xmin + w.xmax) / 2 == pytest.approx(1030.0)
    assert (w.ymin + w.ymax) / 2 == pytest.approx(2015.0)
    assert w.width == pytest.approx(20.0)
    # no collapsed building, water only near the east building: the window goes there
    w2 = closeup_window(SPEC, layers[1:], fluid=[{"x": np.array([1047.0]), "y": np.array([2020.0])}], dx=S)
    assert (w2.xmin + w2.xmax) / 2 == pytest.approx(1047.0)
    w3 = closeup_window(SPEC, layers, centre=(1058.0, 2001.0), half_width=6.0)
    assert (w3.xmax, w3.ymin) == (1060.0, 2000.0) and w3.width == pytest.approx(12.0)


def test_crop_to_content_crops_all_panels_alike():
    a = np.full((50, 60, 3), 255, np.uint8)
    b = a.copy()
    a[10:20, 5:15] = 0
    b[30:35, 40:50] = 0
    (ca, cb), = crop_to_content([[a, b]], pad=0)
    assert ca.shape == cb.shape == (25, 45, 3)


def test_plot_flow_writes_both_figures(city, tmp_path):
    ov, cu = tmp_path / "flow_overview.png", tmp_path / "flow_closeup.png"
    info = plot_flow(city.frames, city.elevation, city.buildings, ov, cu, n_times=2,
                     panel_size=(320, 220), history="test history")
    assert info["times"] == pytest.approx([2.0, 4.0])
    assert isinstance(info["window"], Window)
    # speeds are 3..3.9 m/s (vy = -3 x (1 + 0.3 z/zmax)): the 99.5th percentile rounds up to 3.9
    assert info["clim"] == pytest.approx((0.0, 3.9))
    for p in (ov, cu):
        check_image(p, min_w=500, min_h=400)
        with Image.open(p) as im:
            assert im.info.get("Description") == "test history"
    with pytest.raises(CCDError, match="no frame of both runs"):
        plot_flow(city.frames, city.elevation, city.buildings, ov, cu, times=[4.5],
                  panel_size=(320, 220))


# ------------------------------------------------------------------------------------ animation

def test_pick_frames_keeps_first_and_last():
    assert pick_frames(5, 60) == [0, 1, 2, 3, 4]
    p = pick_frames(1000, 60)
    assert len(p) == 60 and p[0] == 0 and p[-1] == 999 and p == sorted(set(p))
    with pytest.raises(CCDError):
        pick_frames(10, 1)


def test_animation_gif_moves(city, tmp_path):
    gif, page = tmp_path / "flow_damaged.gif", tmp_path / "flow_damaged.html"
    info = animate_flow(city.frames["damaged"], city.elevation, city.buildings["damaged"], gif,
                        case="damaged", max_frames=4, size=(240, 170), out_html=page)
    # 6 frames, at most 4 shown: indices rint(linspace(0, 5, 4)) = 0, 2, 3, 5
    assert info["times"] == pytest.approx([2e-4, 2.0002, 3.0002, 5.0])
    with Image.open(gif) as im:
        assert im.format == "GIF" and im.size == (240, 170) and im.n_frames == 4
        frames = []
        for k in range(im.n_frames):
            im.seek(k)
            frames.append(np.asarray(im.convert("RGB"), dtype=np.int16))
    assert all(f.std() > 10 for f in frames)
    assert np.abs(frames[0] - frames[-1]).mean() > 1.0          # the water moved
    text = page.read_text()
    assert "data:image/gif;base64," in text and "damaged" in text


# ------------------------------------------------------------------------------------ maps, gauges

def test_inundation_maps(city, tmp_path):
    out = tmp_path / "inundation_maps.png"
    plot_maps(city.grids, city.buildings, out, elevation_path=city.elevation, history="h")
    a = check_image(out, min_w=1000, min_h=600)
    # the Blues/viridis/plasma maps put saturated colours on the page, not only greys
    assert (np.ptp(a.astype(int), axis=2) > 60).mean() > 0.02


def test_inundation_maps_refuse_different_grids(city, tmp_path):
    other = GridSpec(X0, Y0, 1.0, 31, 41)
    z = np.zeros((other.ny, other.nx))
    bad = write_grid(tmp_path / "bad.nc", other, {"max_depth": z, "max_speed": z, "arrival_time": z,
                                                   "max_momentum_flux": z},
                     CRS, history="test")
    with pytest.raises(CCDError, match="differs from the intact case"):
        plot_maps({"intact": city.grids["intact"], "damaged": bad}, city.buildings, tmp_path / "x.png")


def test_difference_map(city, tmp_path):
    out = tmp_path / "inundation_difference.png"
    plot_difference(city.diff, out, city.buildings, elevation_path=city.elevation)
    a = check_image(out, min_w=800, min_h=600).astype(int)
    # the damaged water went 2 m further south: 2 rows of 61 vertices are wet in the damaged case only,
    # drawn in tab:red (214, 39, 40) in the wet_change panel
    assert city.diff_info["wet_only_damaged"] == 2 * 61 and city.diff_info["wet_only_intact"] == 0
    red = (np.abs(a - np.array([214, 39, 40])).sum(axis=2) < 12).sum()
    assert red > 200, red


def test_gauges_plot_and_reader(city, tmp_path):
    g = read_gauges_csv(city.gauges["damaged"])
    assert list(g) == ["g1", "g2"]
    np.testing.assert_allclose(g["g2"]["depth"], 1.4 * np.clip(np.array(TIMES) - 2.5, 0, None))
    out = tmp_path / "gauges.png"
    plot_gauges(city.gauges, out)
    check_image(out, min_w=800, min_h=300)
    bad = tmp_path / "bad.csv"
    bad.write_text("gauge,time,depth\n")
    with pytest.raises(CCDError, match="columns"):
        read_gauges_csv(bad)


# ------------------------------------------------------------------------------------ report tables

def test_table_3_1_page(city, tmp_path):
    out = tmp_path / "table_3_1.html"
    tsunami = {"particle_spacing": 2.0, "smoothing_length_factor": 1.3, "rho0": 1000.0, "c0": None,
               "water": {"level": 30.0}, "initial_velocity": [0.0, -5.0, 0.0]}
    sph = {"nu": 1e-6, "dt": None, "cfl": 0.25, "end_time": 20.0, "frame_interval": 1.0,
           "xsph_eps": 0.5, "alpha": 0.0, "density_diffusion": "none"}
    particle_table(city.counts, table_settings(tsunami, sph), out)
    text = out.read_text()
    assert read_counts(city.counts["damaged"])[("boundary", "all")] == 4900
    for s in ("1,234", "5,000", "4,900", "6,234", "6,134", "intact", "damaged", "1e-06", "2.6",
              "3,694,981"):
        assert s in text, s


def test_csv_table_page(city, tmp_path):
    src = tmp_path / "damage_summary.csv"
    src.write_text("bid,collapsed,drift_max\n1,False,0.004\n2,True,0.031\n")
    out = csv_table(src, tmp_path / "building_damage.html", "Damage <table>")
    text = out.read_text()
    assert html.escape("Damage <table>") in text
    assert "<td class='n'>0.031</td>" in text and "<td>True</td>" in text and "2 rows" in text
    with pytest.raises(CCDError, match="does not exist"):
        csv_table(tmp_path / "none.csv", tmp_path / "x.html", "x")
