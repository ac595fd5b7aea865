"""Known answer with the real solver: the 2D dam break of the SPH validation (solvers/sph/cases.py
dam_break_2d: a column L = 0.1 m wide and 2L high at the back wall of a flat tank 4L long, Martin &
Moyce 1952, n^2 = 2), run by ``python -m solvers.sph`` and mapped by scripts/map_inundation.py onto a
CCD grid along the channel whose vertices sit on the particle lattice (as in the city pipeline).

Checks: the arrival times against the surge-front positions in the solver's own frames (exact to one
frame interval and one bin), the surge front implied by the arrival map against the Martin & Moyce
experiment, the maximum depth inside the initial column (= 2L exactly, volume depth), and the maximum
speed against the front's propagation speed.

Takes ~3 s of solver time (the solver's numba kernels are compiled and cached by its own tests).
"""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ccd import GridSpec, read_grid, write_grid
from scripts.map_inundation import Settings, iter_frames, map_inundation
from solvers.sph.cases import dam_break_2d
from solvers.sph.particle_file import write_particle_file

ROOT = Path(__file__).resolve().parent.parent
L, DX = 0.1, 0.01          # column width, particle spacing = grid spacing (m)
B = 2 * DX                 # the default bin: 2 particle spacings
T_END, DT = 0.2, 0.005     # front at ~3.5 L (before the far wall at 4 L); frames every 5 ms
G = 9.81

# Martin & Moyce (1952) Fig. 3, n^2 = 2, a = 2.25 in, digitised by PySPH (pypr/pysph @ a57e6534,
# BSD-3, pysph/examples/db_exp_data.py mm_data_2; the first five rows of the project's copy
# martin_moyce1952_a2.25in.txt of the SPH validation data): T = t sqrt(2g/a), Z/a
MM_DATA = np.array([[0.832, 1.217], [1.219, 1.474], [1.997, 2.292], [2.547, 2.995], [3.345, 4.134]])


@pytest.fixture(scope="module")
def dam_break(tmp_path_factory):
    out = tmp_path_factory.mktemp("dambreak")
    arrays, attrs = dam_break_2d(column_width=L, dx=DX)
    write_particle_file(out / "particles.nc", arrays, attrs)
    res = subprocess.run([sys.executable, "-m", "solvers.sph", "run", str(out / "particles.nc"),
                          "--out", str(out / "sph"), "--end-time", str(T_END),
                          "--frame-interval", str(DT), "--no-vtk", "--quiet"],
                         cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    # the channel: vertices on the particle lattice x = (i + 1/2) dx (columns [2k dx, (2k+2) dx)),
    # flat floor at z = 0 (the tank's inner face)
    spec = GridSpec(0.5 * DX, 0.0, DX, int(round(4 * L / DX)), 2)
    write_grid(out / "elevation.nc", spec, {"elevation": np.zeros((2, spec.nx))}, "EPSG:32756",
               history="test channel")
    maps = {}
    for mode in ("frame", "linear"):
        # wet = one particle in the column (a depth of dx^2 / b = dx/2) is enough
        map_inundation(out / "sph", out / "particles.nc", out / "elevation.nc", None, None,
                       out / f"inundation_{mode}.nc", None,
                       Settings(wet_threshold=0.25 * DX, arrival_interpolation=mode))
        maps[mode] = read_grid(out / f"inundation_{mode}.nc")
    # the solver's own surge front: the farthest fluid particle on the floor (within 2h of it)
    times, front = [], []
    for fr in iter_frames(out / "sph"):
        ok = np.isfinite(fr.x) & (fr.z < 2 * fr.h)
        times.append(fr.time)
        front.append(fr.x[ok].max())
    return maps, np.array(times), np.array(front), attrs


def test_arrival_times_match_the_solver_front(dam_break):
    """'frame' arrival at a vertex = first frame whose floor front has entered the vertex's column
    (front >= the column's west edge), to within one frame interval; 'linear' arrival lies in the
    interval ending there. Over the run-out 1.2 L .. 3.4 L."""
    maps, times, front, _ = dam_break
    x = maps["frame"]["x"].values
    arr = maps["frame"]["arrival_time"].values[0]
    lin = maps["linear"]["arrival_time"].values[0]
    sel = (x > 1.2 * L) & (x < 3.4 * L)
    assert sel.sum() >= 20
    assert maps["frame"].attrs["bin_size_m"] == B
    edge = np.floor(x[sel] / B) * B                       # column edges at 0, B, 2B, ...
    t_front = np.array([times[np.argmax(front >= e)] for e in edge])
    assert np.all(np.isfinite(arr[sel]))
    np.testing.assert_allclose(arr[sel], t_front, atol=DT + 1e-9)
    exact = np.mean(np.abs(arr[sel] - t_front) < 1e-6)      # float32 storage
    assert exact >= 0.8, exact          # mostly the very same frame
    assert np.all((lin[sel] <= arr[sel] + 1e-7) & (lin[sel] >= arr[sel] - DT - 1e-7))
    # beyond the last front the cells are never wet
    assert np.all(np.isnan(arr[x > front[-1] + DX]))


def test_front_from_arrival_map_within_one_bin_of_the_solver_front(dam_break):
    """At every frame the wet region of the arrival map ends in the column holding the solver's
    floor front (to one bin)."""
    maps, times, front, _ = dam_break
    x = maps["frame"]["x"].values
    arr = maps["frame"]["arrival_time"].values[0]
    for t, f in zip(times, front):
        if f < 1.2 * L:
            continue
        z_map = np.floor(x[np.isfinite(arr) & (arr <= t + 1e-6)].max() / B) * B + 0.5 * B
        assert abs(z_map - f) <= B, (t, z_map, f)               # z_map: centre of the last wet column


def test_front_against_martin_moyce(dam_break):
    """The surge front of the arrival map against Martin & Moyce (1952): WCSPH fronts run ahead of
    this experiment by up to about 10 % (the gate of the experiment did not open instantly), and
    the map places the front to half a bin (b/2 = dx, the centre of the last wet column) and half a
    frame of travel (front speed x DT/2, the frame nearest to the experiment's time)."""
    maps, times, front, _ = dam_break
    x = maps["frame"]["x"].values
    arr = maps["frame"]["arrival_time"].values[0]
    data = MM_DATA
    scale = np.sqrt(2 * G / L)
    v_front = 2.0           # m/s, above the fitted front speed (~1.8 m/s, next test)
    worst = 0.0
    for T, zl in data:
        t = T / scale
        if t > times[-1] or zl > 3.4:
            continue
        k = int(np.argmin(np.abs(times - t)))   # the frame nearest to t
        last = x[np.isfinite(arr) & (arr <= times[k] + 1e-6)].max()
        z_map = (np.floor(last / B) + 0.5) * B / L               # centre of the last wet column
        tol = 0.10 * zl + (0.5 * B + 0.5 * v_front * DT) / L
        worst = max(worst, abs(z_map - zl) / zl)
        print(f"T={T:.3f} Z/L: Martin & Moyce {zl:.3f}, arrival map {z_map:.3f}, solver front "
              f"{np.interp(t, times, front) / L:.3f}, tolerance {tol:.3f}")
        assert abs(z_map - zl) <= tol, (T, z_map, zl)
    print(f"largest relative front deviation from Martin & Moyce: {worst:.3f}")


def test_max_depth_and_speed(dam_break):
    """Inside the initial column the maximum depth is its height 2L: the particles' masses are
    rho dx^2 (cases.py), so sum(m/rho)/b = 2L exactly at t = 0, and the collapsing column is not
    deeper later; its volume grows at most by the release of the initial compression, g 2L / c0^2
    (0.45 %), and a column of 2 x 20 particles may hold one particle more than the water above it
    (1/40 = 2.5 %): the tolerance is the sum. Along the run-out the maximum speed of a column is reached as the tip passes, where the
    fluid moves with the front (kinematic condition at the tip, and the depth-averaged velocity of a
    dam-break wave grows towards the front): it matches the front speed fitted to the solver's front
    positions over 1.5 L .. 3.4 L within 15 % (velocity noise of WCSPH particles, sampling at frames)."""
    maps, times, front, _ = dam_break
    ds = maps["frame"]
    x = ds["x"].values
    dmax = ds["max_depth"].values[0]
    smax = ds["max_speed"].values[0]
    _, _, _, attrs = dam_break
    inside = x < L
    assert np.all(dmax[inside] >= 2 * L * (1 - 1e-6))
    rtol = G * 2 * L / attrs["c0"] ** 2 + DX ** 2 / (B * 2 * L)
    assert np.all(dmax[inside] <= 2 * L * (1 + rtol)), (dmax[inside].max(), rtol)
    print(f"max depth in the initial column: {dmax[inside].max():.5f} m (2L = {2 * L} m)")
    assert np.all(dmax[(x > L + B) & (x < 3.4 * L)] < 2 * L)
    win = (front > 1.5 * L) & (front < 3.4 * L)
    v_front = np.polyfit(times[win], front[win], 1)[0]
    sel = (x > 1.5 * L) & (x < 3.4 * L)
    ratio = np.median(smax[sel]) / v_front
    print(f"front speed {v_front:.3f} m/s, median max speed {np.median(smax[sel]):.3f} m/s")
    assert 1.6 < v_front < 2.2      # Martin & Moyce's slope dZ/dT ~ 1.3-1.4: 1.3 L sqrt(2g/L) = 1.8 m/s
    assert abs(ratio - 1) < 0.15, ratio
    assert np.all(smax[x > front[-1] + DX] == 0)
