"""Wall geometry for the wall treatments and the loads (solvers/sph/walls.py), from the CCD GRID
(arrow vi) and from the laboratory builders: ghost points, normals and exposed-face areas."""

import math

import numpy as np
import pytest

from ccd.grid import GridSpec
from scripts.build_particles import Settings, generate_particles
from solvers.sph import cases
from solvers.sph.boundaries import WallTable
from solvers.sph.params import SPHParams
from solvers.sph.particle_file import read_particle_file, write_particle_file
from solvers.sph.solver import Simulation
from solvers.sph.state import ParticleState


def _settings(**kw):
    cfg = {"particle_spacing": 1.0, "input_region": {"box": {"xmin": 0, "ymin": 0, "xmax": 3,
                                                             "ymax": 30}},
           "water": {"height": 2.0}, "initial_velocity": [1.0, 0.0, 0.0]}
    cfg.update(kw)
    return Settings.from_config(cfg)


def _boundary(a, x, y, z):
    b = np.flatnonzero((a["kind"] == 1) & (a["x"] == x) & (a["y"] == y) & (a["z"] == z))
    assert b.size == 1, (x, y, z)
    i = b[0]
    return (np.array([a["wall_x"][i], a["wall_y"][i], a["wall_z"][i]]),
            np.array([a["area_x"][i], a["area_y"][i], a["area_z"][i]]), int(a["building_id"][i]))


def test_ground_normals_and_ghosts_follow_the_dem_slope():
    """A plane sloping 1:10 up towards +x on a 1 m GRID: every ground particle's ghost is mirrored
    across the plane through its column's top along the DEM normal (-0.1, 0, 1)/sqrt(1.01)."""
    spec = GridSpec(0.0, 0.0, 1.0, 31, 31)
    xx = np.arange(31.0)[None, :] * np.ones((31, 1))
    e = 10.0 + 0.1 * xx
    a, at, c, info = generate_particles(spec, e, np.zeros_like(e), _settings())
    n = np.array([-0.1, 0.0, 1.0]) / math.sqrt(1.01)
    checked = 0
    for x in (10.0, 15.0, 20.0):
        for z in range(5, 14):
            b = np.flatnonzero((a["kind"] == 1) & (a["x"] == x) & (a["y"] == 15.0) & (a["z"] == z))
            if not b.size:
                continue
            w, area, body = _boundary(a, x, 15.0, float(z))
            K = info["K"][15, int(x)]
            # distance along the normal to the plane through the column top (K + 1/2) s
            assert np.allclose(w, ((K + 0.5) - z) * n[2] * n, atol=1e-12)
            assert body == -1
            checked += 1
    assert checked >= 6


def test_building_walls_corners_and_roof_edges():
    """A 5 x 5 m building 6 m high on flat ground (1 m lattice): a mid-face wall particle mirrors
    across its face; a particle on the vertical corner edge has two exposed faces and its ghost
    across one of them; a roof-edge particle mirrors upwards; areas point out of the building."""
    spec = GridSpec(0.0, 0.0, 1.0, 31, 31)
    e = np.zeros((31, 31))
    bh = np.zeros_like(e)
    bh[10:15, 10:15] = 6.0                      # columns x, y = 10..14
    bid = np.full(e.shape, -1, np.int32)
    bid[10:15, 10:15] = 42
    a, at, c, info = generate_particles(spec, e, bh, _settings(), building_id=bid)
    # mid-face of the +x wall at mid-height: ghost at +s (mirror across x = 14.5)
    w, area, body = _boundary(a, 14.0, 12.0, 3.0)
    assert np.allclose(w, [0.5, 0, 0]) and np.allclose(area, [1.0, 0, 0]) and body == 42
    # corner edge (x = 14, y = 14) at mid-height: two faces exposed (+x, +y), ghost across one
    w, area, body = _boundary(a, 14.0, 14.0, 3.0)
    assert np.allclose(area, [1.0, 1.0, 0.0]) and body == 42
    assert np.isclose(np.linalg.norm(w), 0.5) and (np.allclose(w, [0.5, 0, 0]) or
                                                   np.allclose(w, [0, 0.5, 0]))
    # roof edge (x = 14, y = 12, z = 6, the top layer): the ghost goes up, faces up and +x
    w, area, body = _boundary(a, 14.0, 12.0, 6.0)
    assert np.allclose(w, [0, 0, 0.5]) and np.allclose(area, [1.0, 0, 1.0]) and body == 42
    # a wall particle below the ground of its neighbour (z = -1) has no exposed face
    w, area, body = _boundary(a, 14.0, 12.0, -1.0)
    assert np.allclose(area, 0.0)
    # roof area and wall area of the building add up to its surface above the ground
    bld = a["building_id"] == 42
    A = np.column_stack([a["area_x"], a["area_y"], a["area_z"]])[bld]
    assert A[:, 2].sum() == pytest.approx(25.0)             # the 5 x 5 roof
    assert A[:, 0].clip(min=0).sum() == pytest.approx(5 * 6)  # the +x face, 5 m wide, 6 m high
    assert np.allclose(A.sum(axis=0)[:2], 0.0)              # closed: opposite faces cancel
    # ground particles take no building id
    assert np.all(a["building_id"][(a["kind"] == 1) & ~bld] == -1)


def test_tank_corner_ghost_is_mirrored_through_the_corner():
    a, at = cases.hydrostatic_tank_2d(width=0.02, depth=0.01, dx=0.005)
    b = np.flatnonzero((a["kind"] == 1) & np.isclose(a["x"], -0.0025) & np.isclose(a["z"], -0.0025))
    assert b.size == 1
    i = b[0]
    assert (a["wall_x"][i], a["wall_z"][i]) == (pytest.approx(0.0025), pytest.approx(0.0025))
    assert a["area_x"][i] == 0 and a["area_z"][i] == 0           # a corner voxel: no open face
    # the floor's top layer faces up, the right wall's first layer faces -x
    f = (a["kind"] == 1) & np.isclose(a["z"], -0.0025) & (a["x"] > 0) & (a["x"] < 0.02)
    assert np.allclose(a["area_z"][f], 0.005) and np.allclose(a["wall_z"][f], 0.0025)
    r = (a["kind"] == 1) & np.isclose(a["x"], 0.0225) & (a["z"] > 0) & (a["z"] < 0.015)
    assert np.allclose(a["area_x"][r], -0.005) and np.all(a["building_id"][r] == cases.WALLS["x+"])


def test_sizes_off_the_lattice_are_an_error_not_a_silent_snap():
    with pytest.raises(ValueError, match="not a whole number of spacings.*fix"):
        cases.tank_case(2, ((0, 0, 0), (0.3, 0, 0.2)), ((0, 0, 0), (0.1, 0, 0.0975)), 0.01)
    with pytest.raises(ValueError, match="thinner than one particle layer"):
        cases.dam_break_2d(column_width=0.1, dx=0.01, wet_bed=0.004)
    # obstacles of any height, and a wet bed of whole layers
    a, at = cases.dam_break_2d(column_width=0.1, dx=0.01, wet_bed=0.02,
                               obstacles=[((0.25, 0, 0), (0.28, 0, 0.05))])
    f = a["kind"] == 0
    bed = f & (a["x"] > 0.1)
    assert set(np.round(a["z"][bed], 6)) == {0.005, 0.015}
    assert not np.any(bed & (a["x"] > 0.25) & (a["x"] < 0.28))   # no water inside the obstacle
    assert np.any(a["building_id"] == 1)


def test_mdbc_refuses_a_particle_file_without_wall_geometry(tmp_path):
    a, at = cases.hydrostatic_tank_2d(width=0.05, depth=0.02, dx=0.005)
    plain = {k: v for k, v in a.items() if not k.startswith(("wall_", "area_", "building"))}
    path = write_particle_file(tmp_path / "old.nc", plain, at)
    with pytest.raises(ValueError, match="needs the wall geometry.*rebuild the particle file"):
        Simulation.from_particle_file(path, SPHParams(boundary="mdbc"))
    # the same file runs the study's dynamic boundary, but not with the wall Riemann term
    Simulation.from_particle_file(path, SPHParams(boundary="dbc"))
    with pytest.raises(ValueError, match="riemann-limiter needs the wall normal.*rebuild the "
                                         "particle file"):
        Simulation.from_particle_file(path, SPHParams(boundary="dbc", riemann_limiter=3.0))
    with pytest.raises(ValueError, match="wall-viscosity-direction normal needs the wall normal"):
        Simulation.from_particle_file(path, SPHParams(boundary="dbc",
                                                      wall_viscosity_direction="normal"))
    with pytest.raises(ValueError, match="wall-friction needs the wall normal.*rebuild the "
                                         "particle file"):
        Simulation.from_particle_file(path, SPHParams(boundary="dbc", wall_friction=0.003))
    # a file with the geometry round-trips it
    path = write_particle_file(tmp_path / "new.nc", a, at)
    arrays, _ = read_particle_file(path)
    t = WallTable.from_arrays(arrays, arrays["kind"])
    b = a["kind"] == 1
    # unit normals out of the solid, along the wall vector
    assert np.allclose(np.linalg.norm(t.normal, axis=1), 1.0)
    assert np.allclose(t.normal, t.wall / np.linalg.norm(t.wall, axis=1)[:, None])
    assert np.array_equal(t.wall[:, 2], a["wall_z"][b]) and np.array_equal(t.body, a["building_id"][b])
    sim = Simulation(ParticleState.from_arrays(arrays), at, SPHParams(boundary="mdbc"), walls=t)
    assert sim.halo_extra == pytest.approx(2 * t.max_offset_xy())


def test_mdbc_skips_only_the_boundary_particles_no_fluid_can_reach():
    """mDBC leaves a boundary particle with no fluid within (2 + skin/2) h at rho0 without making
    its ghost's sums (the floor's third layer under a 2D tank of water, the walls above it) and
    extrapolates the others: the fluid's rates do not depend on the skipped particles' densities
    (set to 1500 kg/m3 they change no rate by a bit), and no particle within 2h of the fluid is
    skipped. The margin covers the half-step motion (below skin h / 2), so the skip holds for both
    evaluations of a step."""
    arrays, attrs = cases.tank_case(2, ((0, 0, 0), (0.4, 0, 0.3)), ((0, 0, 0), (0.4, 0, 0.2)), 0.01)
    sim = Simulation.from_arrays(arrays, attrs, SPHParams())
    sim.use_threads(1)
    sim._sort()
    sim._set_boundary()
    s = sim.state
    fl, bd = np.flatnonzero(s.kind == 0), np.flatnonzero(s.kind == 1)
    dist = np.sqrt((s.x[bd, None] - s.x[None, fl]) ** 2 + (s.z[bd, None] - s.z[None, fl]) ** 2).min(1)
    skipped = bd[dist >= (2.0 + 0.5 * sim.params.skin) * sim.h]
    within = bd[dist < 2.0 * sim.h]
    assert skipped.size > 100 and within.size > 100
    assert np.all(s.rho[skipped] == sim.rho0)
    floor = within[s.z[within] < 0]
    assert floor.size > 50 and np.all(s.rho[floor] > sim.rho0)  # hydrostatic, extrapolated

    def fluid_rates():
        sim.backend.rates(s, sim.walls)
        ws = sim.backend.ws
        return [getattr(ws, k)[fl].copy() for k in ("ax", "az", "drho", "xsx", "xsz")]

    before = fluid_rates()
    s.rho[skipped] = 1500.0
    for a, b in zip(before, fluid_rates()):
        assert np.array_equal(a, b)
    s.rho[within[:5]] = 1500.0  # and the test sees a change where one matters
    assert not all(np.array_equal(a, b) for a, b in zip(before, fluid_rates()))


def _beach_with_fluid(a, at, xb, fluid):
    """The boundary particles of beach arrays ``a`` within 0.1 m of x = ``xb`` with the fluid
    particles ``fluid`` ([n, 3]: x, z, rho; the beach's particle mass), their mDBC densities set."""
    near = (a["kind"] == 1) & (np.abs(a["x"] - xb) < 0.1)
    arrays = {k: v[near] for k, v in a.items()}
    nf = fluid.shape[0]
    extra = {"x": fluid[:, 0], "z": fluid[:, 1], "rho": fluid[:, 2],
             "mass": np.full(nf, 0.10001135976430325),   # a hydrostatic particle of the run
             "kind": np.zeros(nf, np.int8), "building_id": np.full(nf, -1, np.int32)}
    arrays = {k: np.concatenate([v, extra.get(k, np.zeros(nf)).astype(v.dtype)])
              for k, v in arrays.items()}
    sim = Simulation.from_arrays(arrays, at, SPHParams(boundary="mdbc"))
    sim.use_threads(1)
    sim._sort()
    sim._set_boundary()
    return sim.state


# States that runs on a 1:19.85 beach (d/dx = 20) stopped in: a boundary particle (x, z) of the
# second layer under the still water's film tip and the fluid around it (x, z, rho; the run's mass).
FILM_TIP = {
    # four fluid neighbours at the ghost (944-1113 kg/m3): their first-order solve passes the
    # determinant test but gives 798 kg/m3 at the ghost, 1539 kg/m3 extrapolated to the particle
    "barely determined ghost": ((4.2209608082054295, 0.17545759263864455), [
        [4.193502961606923, 0.19461718447252765, 1000.9396500127189],
        [4.201296553967831, 0.19651744698525347, 977.5563585781217],
        [4.2135368132086946, 0.19926623870497445, 945.5470073588168],
        [4.21989406125176, 0.19944938237028775, 943.54855185154],
        [4.230089173304423, 0.19336293074166963, 1112.6065950447628]]),
    # a splash particle at 704 kg/m3 above the film: the ghost's value (890 kg/m3) lies within its
    # neighbours' range, but its gradient carries it to 1564 kg/m3 three spacings away
    "gradient beyond the range": ((4.161036801371212, 0.1724387509845278), [
        [4.123490771653879, 0.19557902901169333, 998.9759470765758],
        [4.134070148867035, 0.1954454290407041, 1000.9302760750818],
        [4.143174575255994, 0.19462320801094862, 999.4589355655822],
        [4.156185542687108, 0.19734865476043173, 991.1448909464219],
        [4.159462021592744, 0.19848769485256723, 975.7933923216883],
        [4.186239743703158, 0.1962552539041205, 998.0783621637896],
        [4.191013525886293, 0.19629402846149793, 1013.2638293275838],
        [4.167810696695384, 0.21212543442591117, 703.8356242944163]]),
}


@pytest.mark.parametrize("state", sorted(FILM_TIP))
def test_mdbc_does_not_trust_the_sums_of_a_film_tip(state):
    """mDBC at the tip of a film on a beach (:data:`FILM_TIP`, densities that threw the film off
    the beach and stopped the runs): a ghost value outside its neighbours' range takes the Shepard
    value, a gradient extrapolation beyond it the hydrostatic one; here both floored at rho0."""
    (xb, zb), fluid = FILM_TIP[state]
    a, at = cases.beach_flume_2d(depth=0.2, dx=0.01)
    s = _beach_with_fluid(a, at, xb, np.asarray(fluid))
    i = np.flatnonzero((s.kind == 1) & (np.abs(s.x - xb) < 1e-12) & (np.abs(s.z - zb) < 1e-12))
    assert i.size == 1
    assert s.rho[i[0]] == 1000.0          # not 1539 / 1564


@pytest.mark.parametrize("dim", [2, 3])
def test_wall_friction_is_the_drag_law_over_a_floor(dim):
    """A layer of water sliding at U over the floor of a tank, through the rate loop: the bed shear
    of --wall-friction C_f on the fluid above the floor (away from the side walls, whose own shear
    is left out) is rho C_f U^2 per unit floor area (per unit width in 2D), within 2 %: the kernel
    spreads it over the layers near the floor and delta (physics.wall_friction_thickness) makes
    the lattice's sum the law's. None along the flow's normal walls; nothing without the option."""
    dx, U, cf, depth = 0.01, 1.5, 0.004, 0.06
    lo, hi = (0.0, 0.0, 0.0), (0.4, 0.2, 0.1)
    arrays, attrs = cases.tank_case(dim, (lo, hi), (lo, (0.4, 0.2, depth)), dx)

    def shear(wall_friction):
        sim = Simulation.from_arrays(arrays, attrs, SPHParams(alpha=0.0, nu=0.0,
                                                              wall_friction=wall_friction))
        s = sim.state
        s.vx[s.kind == 0] = U
        sim.backend.from_host(s)
        sim._sort()
        sim._set_boundary()
        sim._evaluate()
        sim.backend.to_host(s)
        ws = sim.backend.ws
        reach = 2.0 * sim.h
        inner = (s.kind == 0) & (s.x > reach) & (s.x < hi[0] - reach)
        if dim == 3:
            inner &= (s.y > reach) & (s.y < hi[1] - reach)
        # the floor under the columns summed: their number times dx^(dim - 1)
        area = np.unique(np.floor(np.column_stack([s.x[inner], s.y[inner]]) / dx),
                         axis=0).shape[0] * dx ** (dim - 1)
        return (float(np.sum(s.mass[inner] * ws.ax[inner])) / area,
                float(np.sum(s.mass[inner] * ws.az[inner])) / area)

    fx1, fz1 = shear(cf)
    fx0, fz0 = shear(0.0)
    assert (fx1 - fx0) == pytest.approx(-1000.0 * cf * U * U, rel=0.01)
    assert abs(fz1 - fz0) < 1e-9 * abs(fx1 - fx0)
