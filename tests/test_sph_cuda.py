"""The CUDA backend (solvers/sph/backends/cuda.py) against the CPU backend and NumPy.

On numba's CUDA simulator (``NUMBA_ENABLE_CUDASIM=1``, which tests/conftest.py sets unless the
environment says otherwise) in CI; ``NUMBA_ENABLE_CUDASIM=0 pytest -m cuda`` on a machine with a
GPU runs the same tests on the device. The simulator runs every GPU thread as a Python thread, so the
cases are tiny (86 to 400 particles); the module takes about three minutes here, most of it the
200-step run.

Tolerances: in double precision both backends sum the same pair terms (solvers/sph/physics.py) over
the neighbours in the same order, so they differ only by the CPU's fastmath reassociation: 1e-12
relative on the rates (the issue's bound; measured ~1e-15). 200 steps of a dam break: positions to
1e-9 m. Single precision: float32 state (eps 6e-8) in the pressure term, whose pair contributions
are ~10 x the net acceleration (p / (rho dx) against g), so 1e-3 of max |a|.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from solvers.sph import cases
from solvers.sph.backends import cuda as CB
from solvers.sph.params import SPHParams
from solvers.sph.solver import Simulation
from solvers.sph.state import ParticleState

pytestmark = pytest.mark.cuda
ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(autouse=True)
def _simulator_switching():
    """The simulator's threads hand the GIL to each other at every barrier: a short switch interval
    makes it ~5x faster (no effect on a device)."""
    old = sys.getswitchinterval()
    sys.setswitchinterval(5e-4)
    yield
    sys.setswitchinterval(old)


def test_backend_is_available():
    """numba-cuda is a test extra: the tests below must run, not skip."""
    assert CB.available(), "numba-cuda missing, or NUMBA_ENABLE_CUDASIM=0 without a GPU"


def _dam(width=0.02):
    """A 2D dam break of 170 particles (32 fluid) by default."""
    return cases.dam_break_2d(column_width=width, dx=0.005)


def _pair(arrays, attrs, cpu_steps=0, precision="double", **params):
    """A CPU simulation advanced ``cpu_steps`` steps and a CUDA one started from its state."""
    cpu = Simulation.from_arrays(arrays, attrs, SPHParams(**params))
    cpu.use_threads(1)
    for _ in range(cpu_steps):
        cpu.step()
    state = ParticleState.from_arrays(cpu.state.arrays(), pid=cpu.state.pid)
    gpu = Simulation(state, attrs, SPHParams(backend="cuda", precision=precision, **params),
                     walls=cpu.walls)
    return cpu, gpu


def _rates(sim):
    """Sort, boundary densities and rates at the current state; rates and densities on the host."""
    sim._sort()
    sim._set_boundary()
    sim._evaluate()
    be = sim.backend
    sim.sync_host()
    if be.name == "cpu":
        w = {k: getattr(be.ws, k).copy() for k in ("ax", "az", "drho", "xsx", "xsz")}
    else:
        w = {k: be.w[k].copy_to_host()[:sim.state.n].astype(float) for k in
             ("ax", "az", "drho", "xsx", "xsz")}
    w["rho"] = sim.state.rho.copy()
    order = np.argsort(sim.state.pid)
    return {k: v[order] for k, v in w.items()}


GROUPS = {"ax": ("ax", "az"), "az": ("ax", "az"), "xsx": ("xsx", "xsz"), "xsz": ("xsx", "xsz")}


def _assert_close(cpu, gpu, rel, what):
    """Each rate against the size of its vector, accelerations against max(|a|, g): a component
    near 0 by cancellation (a tank at rest, where the pressure gradient balances g pair by pair) is
    compared with the scale of the terms that cancel, not with itself."""
    for k in cpu:
        scale = max(max(np.abs(cpu[g]).max() for g in GROUPS.get(k, (k,))), 1e-30)
        if k in ("ax", "az"):
            scale = max(scale, 9.81)
        err = np.abs(cpu[k] - gpu[k]).max() / scale
        assert err <= rel, f"{what}: {k} differs by {err:.3g} of max |{k}| (bound {rel:g})"


@pytest.mark.parametrize("boundary", ["mdbc", "adami", "dbc"])
def test_rates_match_cpu_in_double(boundary):
    """After 5 CPU steps (the water moving, walls loaded), one evaluation on each backend."""
    cpu, gpu = _pair(*_dam(), cpu_steps=5, boundary=boundary)
    _assert_close(_rates(cpu), _rates(gpu), 1e-12, boundary)


def test_rates_match_cpu_with_the_riemann_term():
    """The Riemann dissipation (fluid pairs along their line, wall pairs along the wall normal,
    which each backend reads from the wall table its own way) in both backends' rate loops."""
    cpu, gpu = _pair(*_dam(), cpu_steps=20, riemann_limiter=3.0)
    off = _rates(Simulation(ParticleState.from_arrays(cpu.state.arrays(), pid=cpu.state.pid),
                            cpu.attrs, SPHParams(), walls=cpu.walls))
    on = _rates(cpu)
    # the term acts on this state (else the comparison below would not test it)
    assert np.abs(on["az"] - off["az"]).max() > 1e-3 * 9.81
    _assert_close(on, _rates(gpu), 1e-12, "riemann")


def test_rates_match_cpu_with_the_wall_normal_viscosity():
    """The artificial viscosity of wall pairs on the wall-normal velocity only (the same pass over
    the wall neighbours as the Riemann term) in both backends' rate loops."""
    cpu, gpu = _pair(*_dam(), cpu_steps=20, wall_viscosity_direction="normal")
    off = _rates(Simulation(ParticleState.from_arrays(cpu.state.arrays(), pid=cpu.state.pid),
                            cpu.attrs, SPHParams(), walls=cpu.walls))
    on = _rates(cpu)
    assert np.abs(on["ax"] - off["ax"]).max() > 1e-4 * 9.81   # it differs from the pair-line term
    _assert_close(on, _rates(gpu), 1e-12, "wall-normal viscosity")


def test_rates_match_cpu_with_the_wall_friction():
    """The bed shear of --wall-friction (the same pass over the wall neighbours, with the wall
    normal) in both backends' rate loops, with the wall-normal viscosity as a user would pair it."""
    cpu, gpu = _pair(*_dam(), cpu_steps=20, wall_viscosity_direction="normal", wall_friction=0.01)
    off = _rates(Simulation(ParticleState.from_arrays(cpu.state.arrays(), pid=cpu.state.pid),
                            cpu.attrs, SPHParams(wall_viscosity_direction="normal"),
                            walls=cpu.walls))
    on = _rates(cpu)
    assert np.abs(on["ax"] - off["ax"]).max() > 1e-4 * 9.81   # the shear acts on this state
    _assert_close(on, _rates(gpu), 1e-12, "wall friction")


def test_rates_match_cpu_with_particle_shifting():
    """The shift (the concentration gradient over every neighbour, in the transport velocity) in
    both backends' rate loops."""
    cpu, gpu = _pair(*_dam(), cpu_steps=20, shifting=2.0)
    off = _rates(Simulation(ParticleState.from_arrays(cpu.state.arrays(), pid=cpu.state.pid),
                            cpu.attrs, SPHParams(), walls=cpu.walls))
    on = _rates(cpu)
    assert np.abs(on["xsx"] - off["xsx"]).max() > 1e-4   # m/s: the shift acts on this state
    _assert_close(on, _rates(gpu), 1e-12, "shifting")


def test_rates_match_cpu_in_3d():
    """The 3D paths (the 4 x 4 mDBC solve, y neighbours): a small hydrostatic tank."""
    arrays, attrs = cases.hydrostatic_tank_3d(length=0.04, width=0.03, depth=0.03, dx=0.01)
    cpu, gpu = _pair(arrays, attrs, cpu_steps=2)
    _assert_close(_rates(cpu), _rates(gpu), 1e-12, "3d mdbc")


def test_single_precision_rates():
    cpu, gpu = _pair(*_dam(), cpu_steps=5, precision="single")
    assert gpu.backend.d["x"].dtype == np.float32
    _assert_close(_rates(cpu), _rates(gpu), 1e-3, "single")


def test_dam_break_200_steps_matches_cpu():
    """The issue's check: 200 steps of a small dam break (126 particles, default physics: mDBC,
    Fourtakas diffusion, artificial viscosity) give the same particles to 1e-9 m."""
    arrays, attrs = _dam(width=0.015)
    cpu = Simulation.from_arrays(arrays, attrs, SPHParams())
    gpu = Simulation.from_arrays(arrays, attrs, SPHParams(backend="cuda"))
    cpu.use_threads(1)
    for _ in range(200):
        cpu.step()
        gpu.step()
    assert gpu.t == pytest.approx(cpu.t, rel=1e-12)
    gpu.sync_host()
    a, b = cpu.state, gpu.state
    oa, ob = np.argsort(a.pid), np.argsort(b.pid)
    moved = np.sqrt((a.x[oa] - arrays["x"]) ** 2 + (a.z[oa] - arrays["z"]) ** 2).max()
    assert moved > 5e-3  # the column has collapsed by a spacing or more: a real test
    for k in ("x", "z"):
        err = np.abs(getattr(a, k)[oa] - getattr(b, k)[ob]).max()
        assert err < 1e-9, f"{k} differs by {err:.3g} m after 200 steps"
    da, db = cpu.diagnostics(), gpu.diagnostics()
    assert db["n_fluid"] == da["n_fluid"]
    assert db["kinetic_energy"] == pytest.approx(da["kinetic_energy"], rel=1e-9)


def _random_state(rng, n, box=(0.3, 0.2, 0.25)):
    arrays = {"x": rng.uniform(0, box[0], n), "y": rng.uniform(0, box[1], n),
              "z": rng.uniform(0, box[2], n), "vx": rng.normal(size=n), "vy": rng.normal(size=n),
              "vz": rng.normal(size=n), "rho": rng.uniform(990, 1010, n),
              "mass": rng.uniform(0.9, 1.1, n), "kind": (rng.random(n) < 0.3).astype(np.int8),
              "halo": (rng.random(n) < 0.1).astype(np.int8)}
    return ParticleState.from_arrays(arrays)


def _backends():
    arrays, attrs = _dam()
    sim = Simulation.from_arrays(arrays, attrs, SPHParams())
    settings = dict(consts=sim.consts, rho0=1000.0, b_coef=sim.b_coef, gamma=7.0, reach=2,
                    boundary_mode=0, mdbc_extrapolation=0, rho_floor_b=1000.0, dim=3)
    from solvers.sph.backends.cpu import CPUBackend

    return CPUBackend(**settings), CB.CUDABackend(**settings)


def test_sort_is_the_cpu_counting_sort():
    """Device sort (atomic counts, scan, atomic fill, in-cell insertion sort) against the CPU's
    stable counting sort, on a grid of 4,000 cells (three levels of the scan)."""
    rng = np.random.default_rng(7)
    cpu_be, gpu_be = _backends()
    s_cpu = _random_state(rng, 400)
    s_gpu = ParticleState.from_arrays(s_cpu.arrays(), pid=s_cpu.pid)
    gpu_be.from_host(s_gpu)
    origin, counts, inv = np.zeros(3), (20, 10, 20), 1.0 / 0.0151
    p_cpu = cpu_be.sort(s_cpu, origin, counts, inv)
    p_gpu = gpu_be.sort(s_gpu, origin, counts, inv)
    np.testing.assert_array_equal(p_gpu, p_cpu)
    np.testing.assert_array_equal(gpu_be.cells(), cpu_be.cell_start)
    np.testing.assert_array_equal(gpu_be.cellbuf["fluid"].copy_to_host(), cpu_be.fluid_before)
    np.testing.assert_array_equal(gpu_be.cellbuf["near"].copy_to_host(), cpu_be.near_fluid)
    gpu_be.to_host(s_gpu)
    for k in ("x", "pid", "kind", "halo", "rho"):
        np.testing.assert_array_equal(getattr(s_gpu, k), getattr(s_cpu, k))


def test_scan_against_numpy():
    rng = np.random.default_rng(3)
    a = rng.integers(0, 9, 3000).astype(np.int32)
    _, be = _backends()
    d = CB.cuda.to_device(a)
    be._inclusive_scan(d, a.size)
    np.testing.assert_array_equal(d.copy_to_host(), np.cumsum(a))


def test_reductions_against_numpy():
    rng = np.random.default_rng(11)
    _, be = _backends()
    s = _random_state(rng, 300)
    be.from_host(s)
    lo, hi = be.bounds(s)
    np.testing.assert_array_equal(lo, [s.x.min(), s.y.min(), s.z.min()])
    np.testing.assert_array_equal(hi, [s.x.max(), s.y.max(), s.z.max()])
    own = (s.kind == 0) & (s.halo == 0)
    acc = {k: rng.normal(size=s.n) for k in ("ax", "ay", "az")}
    for k, v in acc.items():
        be.w[k] = CB.cuda.to_device(v)
    v2 = s.vx ** 2 + s.vy ** 2 + s.vz ** 2
    a2 = acc["ax"] ** 2 + acc["ay"] ** 2 + acc["az"] ** 2
    got = be.step_limits(s)
    np.testing.assert_allclose(got, [v2[own].max(), a2[own].max(), s.rho[own].max()], rtol=1e-15)
    ke, v2m, m, cnt = be.fluid_sums(s)
    assert cnt == own.sum()
    assert ke == pytest.approx(0.5 * (s.mass * v2)[own].sum(), rel=1e-12)
    assert m == pytest.approx(s.mass[own].sum(), rel=1e-12)
    assert v2m == v2[own].max()
    assert be.first_bad(s, 1e9, 500.0, 1500.0) == -1
    bad = s.rho.copy()
    first_own = int(np.flatnonzero(s.halo == 0)[40])
    bad[first_own] = np.nan
    bad[np.flatnonzero(s.halo == 0)[80]] = 2000.0
    be.d["rho"] = CB.cuda.to_device(bad)
    assert be.first_bad(s, 1e9, 500.0, 1500.0) == first_own
    box_lo, box_hi = np.array([0.05, 0.0, 0.0]), np.array([0.25, 0.2, 0.2])
    out = be.outside_box(s, box_lo, box_hi)
    expect = own & ((s.x < box_lo[0]) | (s.x > box_hi[0]) | (s.z > box_hi[2]))
    np.testing.assert_array_equal(out, expect)


def test_cuda_unavailable_is_a_clear_error(monkeypatch):
    monkeypatch.setattr(CB, "available", lambda: False)
    arrays, attrs = _dam()
    with pytest.raises(RuntimeError, match="fix: install the GPU extra"):
        Simulation.from_arrays(arrays, attrs, SPHParams(backend="cuda"))


def test_cpu_backend_refuses_single_precision():
    arrays, attrs = _dam()
    with pytest.raises(ValueError, match="double precision only"):
        Simulation.from_arrays(arrays, attrs, SPHParams(precision="single"))
    with pytest.raises(ValueError, match="precision='half'"):
        SPHParams(precision="half")


def test_device_memory_per_particle():
    """State (8 floats, kind, pid, halo: 74 B in double), its sort buffer (74 B) and 15 scratch
    floats + cell + perm (128 B): 276 B in double; 42 + 42 + 68 = 152 B in single."""
    arrays, attrs = _dam()
    for precision, expect in (("double", 276), ("single", 152)):
        sim = Simulation.from_arrays(arrays, attrs, SPHParams(backend="cuda", precision=precision))
        assert sim.backend.device_bytes() == pytest.approx(expect)


def test_kernels_compile_for_a_device():
    """Every kernel, in both precisions, typed and lowered to PTX for sm_90 (an H100) by NVVM from
    the test extra (numba-cuda[cu12]), without a GPU: what the simulator cannot check (device
    typing of the shared physics, local arrays, float64 atomics). About 40 s."""
    env = dict(os.environ, NUMBA_ENABLE_CUDASIM="0")
    r = subprocess.run([sys.executable, "-m", "solvers.sph.backends.cuda", "9.0"], env=env,
                       capture_output=True, text=True, timeout=900, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "compiled 54 kernels for sm_90" in r.stdout


def test_rows_in_bands_is_the_host_selection():
    """The device's selection of the particles near the open boundaries' zones (flag, scan,
    compaction) gives the host's indices, halo copies left out, including an unbounded band."""
    from solvers.sph.state import rows_in_bands

    rng = np.random.default_rng(7)
    s = _random_state(rng, 700)
    bands = np.array([[0.05, 0.0, 1.0, 0.0, 0.0, 1.0, -0.04, 0.02, -np.inf, np.inf],
                      [0.25, 0.1, -0.6, 0.8, 0.8, 0.6, -0.03, np.inf, -0.05, 0.05]])
    _, gpu = _backends()
    gpu.from_host(s)
    want = rows_in_bands(s, bands)
    brute = [i for i in range(s.n) if s.halo[i] == 0 and any(
        b[6] <= (s.x[i] - b[0]) * b[2] + (s.y[i] - b[1]) * b[3] <= b[7]
        and b[8] <= (s.x[i] - b[0]) * b[4] + (s.y[i] - b[1]) * b[5] <= b[9] for b in bands)]
    assert 50 < want.size < 600 and want.tolist() == brute
    assert gpu.rows_in_bands(s, bands).tolist() == brute
    assert gpu.rows_in_bands(s, bands[:0]).size == 0


def test_open_boundaries_match_cpu():
    """A 2D flume (150 particles) fed at 0.6 m/s through an inflow buffer and drained through an
    outflow one: 50 steps on the device, in which whole layers enter and leave, give the CPU's
    particles (ids, positions to 1e-9 m), the same counts entered and left, and the mass balance."""
    from solvers.sph.open_boundaries import OpenBoundaries

    arrays, attrs = cases.flume_2d(length=0.48, depth=0.09, dx=0.03)
    arrays["vx"] = np.where(arrays["kind"] == 0, 0.6, 0.0)
    spec = cases.flume_open_boundaries(attrs, {"type": "steady", "level": 0.09, "velocity": 0.6})
    sims = [Simulation.from_arrays(arrays, attrs, SPHParams(backend=b),
                                   open_boundaries=OpenBoundaries(spec)) for b in ("cpu", "cuda")]
    sims[0].use_threads(1)
    for _ in range(50):
        for sim in sims:
            sim.step()
    cpu, gpu = sims
    assert cpu.open.entered == gpu.open.entered > 0 and cpu.open.left == gpu.open.left > 0
    assert gpu.open_totals["mass_balance_error"] < 1e-12
    gpu.sync_host()
    a, b = cpu.state, gpu.state
    oa, ob = np.argsort(a.pid), np.argsort(b.pid)
    assert np.array_equal(a.pid[oa], b.pid[ob]) and np.array_equal(a.kind[oa], b.kind[ob])
    for k in ("x", "z", "vx", "rho"):
        scale = 1.0 if k in ("x", "z", "vx") else 1000.0
        err = np.abs(getattr(a, k)[oa] - getattr(b, k)[ob]).max() / scale
        assert err < 1e-9, f"{k} differs by {err:.3g} (relative to {scale}) after 50 steps"


def test_mpi_rows_are_the_host_format():
    """The halo rows packed on the device are the CPU's rows (pid bit for bit), and unpacking
    writes them where the CPU would."""
    rng = np.random.default_rng(5)
    cpu_be, gpu_be = _backends()
    s = _random_state(rng, 50)
    s.pid = rng.permutation(10 ** 12 + np.arange(50)).astype(np.int64)
    gpu_be.from_host(s)
    idx = np.array([3, 17, 4, 49, 0])
    fields = ("x", "y", "z", "vx", "vy", "vz", "rho", "mass", "kind", "pid")
    rows = cpu_be.pack_rows(s, idx, fields)
    np.testing.assert_array_equal(gpu_be.pack_rows(s, idx, fields), rows)
    new = rows[::-1].copy()
    s2 = ParticleState.from_arrays(s.arrays(), pid=s.pid)
    cpu_be.unpack_rows(s2, idx, fields, new)
    gpu_be.unpack_rows(s, idx, fields, new)
    gpu_be.to_host(s)
    for k in fields:
        np.testing.assert_array_equal(getattr(s, k), getattr(s2, k))


def test_two_ranks_on_the_device_equal_one_cpu_process(tmp_path):
    """mpiexec -n 2 with --backend cuda (each rank its device; here the simulator): 20 steps of
    the 170-particle dam break, its column moving, equal to the serial CPU run to 1e-9 m (halo
    refreshes, migration of particles across the cut and halo appends on the device)."""
    import shutil

    from solvers.sph.output import open_frames
    from solvers.sph.particle_file import write_particle_file

    mpiexec = (shutil.which("mpiexec", path=str(Path(sys.executable).parent))
               or shutil.which("mpiexec"))
    if mpiexec is None:
        pytest.skip("mpiexec (mpich) not installed")
    arrays, attrs = _dam()
    # the column moving at 0.5 m/s towards the far wall: fluid crosses the ranks' cut (migration)
    arrays["vx"] = np.where(arrays["kind"] == 0, 0.5, 0.0)
    path = tmp_path / "dam.nc"
    write_particle_file(path, arrays, attrs)
    env = {**os.environ, "NUMBA_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)}
    args = ["-m", "solvers.sph", "run", str(path), "--max-steps", "20", "--end-time", "1",
            "--no-vtk", "--quiet"]
    for cmd in ([sys.executable, *args, "--out", str(tmp_path / "cpu")],
                [mpiexec, "-n", "2", sys.executable, "-m", "mpi4py", *args, "--backend", "cuda",
                 "--out", str(tmp_path / "gpu2")]):
        r = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    a, b = open_frames(tmp_path / "cpu"), open_frames(tmp_path / "gpu2")
    np.testing.assert_array_equal(a.particle.values, b.particle.values)
    for k in ("x", "z"):
        err = float(np.nanmax(np.abs(a[k].values - b[k].values)))
        assert err <= 1e-9, f"{k} differs by {err} m"
    import json

    domain = json.loads((tmp_path / "gpu2" / "run_info.json").read_text())["domain"]
    assert domain["ranks"] == 2
    # the moving column unbalances the ranks: the tree is rebuilt and particles change rank
    assert domain["rebuilds"] >= 1, "no rebuild, no migration: not a test of migration"
