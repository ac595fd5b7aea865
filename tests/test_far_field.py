"""The far field (issue 16, scripts/far_field.py): ANUGA over the CCD elevation extended beyond the
inflow side, written as the SPH inflow's boundary series.

Physics check: a flat bed everywhere (the CCD grid 10 m below the sea level, the approach at the
same depth), an offshore solitary wave of A = 0.5 m on d = 10 m (A/d = 0.05, nearly linear):
its crest reaches the city's side at t_peak + L / c_swe, with the crest speed of the non-dispersive
shallow-water equations (characteristic speed u + sqrt(g h) at the crest, u from the simple wave
2 (sqrt(g h) - sqrt(g d))): c_swe = 3 sqrt(g (d + A)) - 2 sqrt(g d) (5 % faster than Boussinesq's
sqrt(g (d + A)), which the dispersion of a real wave balances), within 2 %; the velocity
at the crest is c A / (d + A) (mass conservation of a wave of permanent form), within 25 % (the
finite-volume scheme smears the crest over a few cells of 5 m on a wave 2/k = 150 m long). The
series is read back by the solver's reader with stations along the side and the SPH clock.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ccd import GridSpec, write_grid
from scripts.far_field import offshore_stage, run_far_field
from solvers.sph.boundary_series import read

CFG = {"cell_size": 5.0, "extension": 300.0, "sea_level": 0.0, "offshore_depth": 10.0,
       "wave": {"amplitude": 0.5, "t_peak": None}, "duration": 60.0, "output_interval": 0.25,
       "lead": 1.0, "friction": 0.0, "station_spacing": 20.0}


def test_far_field_carries_a_solitary_wave_to_the_side(tmp_path):
    spec = GridSpec(1000.0, 5000.0, 5.0, 21, 21)    # a 100 m x 100 m city, flat 10 m deep
    elev = write_grid(tmp_path / "elevation.nc", spec, {"elevation": np.full((21, 21), -10.0)},
                      "EPSG:32756", "test")
    out = tmp_path / "ff" / "edge_series.nc"
    import os
    import subprocess

    omp = os.environ.get("OMP_NUM_THREADS")
    s = run_far_field(elev, out, tmp_path / "ff.png", CFG, "north", "EPSG:32756",
                      "2000-01-01T00:00:00Z", sph_end_time=40.0, threads=2)
    # ANUGA sets OMP_NUM_THREADS for its kernels; the process's value comes back after the run
    # (later child processes inherit it: `nproc` of the SLURM test cluster read 1 CPU)
    assert os.environ.get("OMP_NUM_THREADS") == omp
    assert int(subprocess.run(["nproc"], capture_output=True, text=True).stdout) == len(
        os.sched_getaffinity(0)) or omp is not None
    series = read(out)
    assert series.x.size == s["stations"] == 6
    np.testing.assert_allclose(series.y, 5100.0)       # the northern side of the CCD grid
    np.testing.assert_allclose(series.x, np.linspace(1000.0, 1100.0, 6))
    # all wet from the start: the SPH clock is the far field's
    assert s["sph_start_s"] == 0.0
    _, wave = offshore_stage(CFG)
    c = math.sqrt(9.81 * 10.5)
    c_swe = 3.0 * c - 2.0 * math.sqrt(9.81 * 10.0)
    k = series.x.size // 2
    i = int(np.argmax(series.eta[k]))
    assert series.t[i] == pytest.approx(wave["t_peak"] + CFG["extension"] / c_swe, rel=0.02)
    assert series.eta[k, i] == pytest.approx(0.5, rel=0.15)
    assert series.u[k, i] == pytest.approx(c * 0.5 / 10.5, rel=0.25)
    assert series.u[k, i] > 0          # into the domain (southward)
    print(f"crest at the side t = {series.t[i]:.3f} s (theory {wave['t_peak'] + CFG['extension'] / c_swe:.3f}),"
          f" eta {series.eta[k, i]:.4f} m (A 0.5), u {series.u[k, i]:.4f} m/s (theory {c * 0.5 / 10.5:.4f})")
    assert (tmp_path / "ff.png").stat().st_size > 0


def test_dry_side_and_a_wave_that_never_arrives(tmp_path):
    """The city 30 m above a sea at 0: the wave stops on the approach; a clear error says so
    and the failed run leaves no files."""
    from ccd import CCDError

    spec = GridSpec(0.0, 0.0, 5.0, 11, 11)
    elev = write_grid(tmp_path / "elevation.nc", spec, {"elevation": np.full((11, 11), 30.0)},
                      "EPSG:32756", "test")
    cfg = dict(CFG, duration=20.0, extension=100.0)
    with pytest.raises(CCDError, match="never reaches the north side"):
        run_far_field(elev, tmp_path / "e.nc", None, cfg, "north", "EPSG:32756",
                      "2000-01-01T00:00:00Z", sph_end_time=5.0)
    # nothing half-written is left: neither the series nor ANUGA's own output of the failed run
    assert not (tmp_path / "e.nc").exists()
    assert not (tmp_path / "far_field.sww").exists()
