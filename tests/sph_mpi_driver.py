"""MPI side of tests/test_sph_mpi.py: run under ``mpiexec -n N python -m mpi4py tests/sph_mpi_driver.py``.

Modes:
``case OUT.nc``               write the small 3D dam break with an obstacle (serial helper)
``outflow OUT.nc``            the same column moving downstream at 1 m/s onto a floor that ends
                              (with the domain box) at x = 0.13 m: fluid leaves the box and is
                              removed on whichever rank holds it (serial helper)
``sparse OUT.nc``             3 fluid particles falling freely, no boundary: on 4 ranks at least one
                              rank owns nothing (serial helper)
``invariants FILE STEPS``     deliberately unbalanced start (rebalance expected), then STEPS steps
                              checking after every step: every particle owned exactly once, count
                              and total mass conserved; every few steps: halos complete (every
                              particle within 2h + skin of an own particle is held)
``trigger FILE``              a raised rebuild trigger falls back to the threshold once balanced
``edge``                      a particle exactly 2h (and one exactly at the halo radius) from the
                              neighbour's edge is sent as a halo, one just beyond is not
``fail``                      rank 1 raises while rank 0 waits in a collective (must abort, no hang)
Prints ``OK <mode> ...`` on rank 0 when every check passed; any failed check raises (aborts the job).
"""

from __future__ import annotations

import sys

import numpy as np


def build_case(path):
    """3D dam break (column 0.12 x 0.06 x 0.10 m) in a 0.30 x 0.06 m tank with a box obstacle,
    dx = 0.01 m: 720 fluid + 4344 boundary particles. Narrow in y, so the k-d cuts are across x,
    the direction of the flow, and particles migrate."""
    from solvers.sph.cases import tank_case
    from solvers.sph.particle_file import write_particle_file

    arr, at = tank_case(3, ((0, 0, 0), (0.3, 0.06, 0.12)), ((0, 0, 0), (0.12, 0.06, 0.1)), 0.01,
                        obstacle=((0.16, 0.02, 0.0), (0.19, 0.04, 0.04)), case="dam3d_obstacle")
    write_particle_file(path, arr, at)
    return arr


def build_outflow_case(path):
    """Column of :func:`build_case` at 1 m/s towards +x; floor, walls and domain box cut at
    x = 0.13 m (no downstream wall, no obstacle): within 200 steps (0.03 s) about 3 lattice
    columns of water leave the box."""
    from solvers.sph.cases import tank_case
    from solvers.sph.particle_file import write_particle_file

    arr, at = tank_case(3, ((0, 0, 0), (0.3, 0.06, 0.12)), ((0, 0, 0), (0.12, 0.06, 0.1)), 0.01,
                        case="dam3d_outflow")
    cut = 0.13
    keep = arr["x"] < cut
    arr = {k: v[keep] for k, v in arr.items()}
    arr["vx"] = np.where(arr["kind"] == 0, 1.0, 0.0)
    at["domain_max"] = [cut, *at["domain_max"][1:]]
    at["c0"] = max(at["c0"], 10 * 2.0)  # 10 x the largest expected speed (1 m/s + collapse)
    write_particle_file(path, arr, at)
    return arr


def build_sparse_case(path):
    """Three fluid particles 0.5 m apart (no neighbours) falling in a large box, no boundary."""
    from solvers.sph.particle_file import write_particle_file

    n = 3
    arr = {"x": np.array([0.25, 0.75, 1.25]), "y": np.full(n, 0.5), "z": np.full(n, 1.0),
           "vx": np.zeros(n), "vy": np.zeros(n), "vz": np.zeros(n), "rho": np.full(n, 1000.0),
           "mass": np.full(n, 1000.0 * 0.01 ** 3), "kind": np.zeros(n, np.int8)}
    # c0 low enough for a fixed dt of 1 ms (cfl 0.25 h / c0 = 1.6 ms): no pairs, no pressure
    at = {"dx": 0.01, "h": 0.013, "rho0": 1000.0, "c0": 2.0, "dim": 3,
          "boundary_method": "dynamic", "boundary_layers": 3, "domain_min": [0.0, 0.0, 0.0],
          "domain_max": [1.5, 1.0, 1.2], "gravity": [0.0, 0.0, -9.81], "case": "sparse"}
    write_particle_file(path, arr, at)
    return arr


def _check(cond, msg):
    if not cond:
        raise AssertionError(msg)


def invariants(path, steps):
    from scipy.spatial import cKDTree

    from solvers.sph.mpi_domain import KDTreeDomain
    from solvers.sph.solver import Simulation

    dom = KDTreeDomain(rebalance_threshold=1.1)
    comm = dom.comm
    sim = Simulation.from_particle_file(path, domain=dom)
    sim.use_threads(1)  # oversubscribed ranks: threads would only compete
    s = sim.state
    n_total = int(dom.allreduce([s.n], "sum")[0])
    m_total = float(dom.allreduce([s.mass.sum()], "sum")[0])
    # deliberately unbalanced: cuts across x every centimetre from the column's back wall
    dom.tree = _skewed_tree(dom.size)
    dom._move(s, everything=True)  # a new tree: boundary particles change owner too
    c = dom._fluid_counts()
    skew = float(c.max() / c.mean())
    _check(skew > 1.1, f"the skewed start is not unbalanced ({skew})")
    dom.migrate(s)
    _check(dom.rebuilds == 1, f"no rebuild after a skewed start ({dom.rebuilds})")
    _check(dom.imbalance <= 1.1, f"imbalance {dom.imbalance} after the rebuild")
    rebuilt_imbalance = dom.imbalance
    radius = dom.radius
    halo_checks = 0
    for k in range(steps):
        sim.step()
        s = sim.state
        own = s.halo == 0
        pids = comm.gather(s.pid[own].copy(), root=0)
        removed = int(dom.allreduce([sim.removed], "sum")[0])
        if dom.is_root:
            allp = np.concatenate(pids)
            _check(allp.size == np.unique(allp).size, f"step {sim.step_count}: a particle is owned twice")
            _check(allp.size == n_total - removed, f"step {sim.step_count}: {allp.size} owned of "
                   f"{n_total}")
        m = float(dom.allreduce([s.mass[own].sum()], "sum")[0])
        # the same masses summed in another order: round-off only
        _check(abs(m - m_total) <= 1e-12 * m_total, f"step {sim.step_count}: mass {m} != {m_total}")
        if k % 5 == 0:
            dom.migrate(s)
            own = s.halo == 0
            # after migration every own particle, fluid or boundary, lies in this rank's rectangle
            wrong = np.count_nonzero(dom.tree.owner(s.x[own], s.y[own]) != dom.rank)
            _check(wrong == 0, f"rank {dom.rank} step {sim.step_count}: {wrong} own particles lie "
                   "outside its rectangle")
            dom.exchange_halos(s, refresh=False)
            own = s.halo == 0
            allxyz = np.concatenate(comm.allgather(np.column_stack([s.x[own], s.y[own], s.z[own]])))
            allpid = np.concatenate(comm.allgather(s.pid[own].copy()))
            tree = cKDTree(allxyz)
            held = set(s.pid.tolist())
            need = set()
            for lst in tree.query_ball_point(np.column_stack([s.x[own], s.y[own], s.z[own]]), radius):
                need.update(allpid[lst].tolist())
            miss = need - held
            _check(not miss, f"rank {dom.rank} step {sim.step_count}: {len(miss)} particles within "
                   f"{radius} m of own particles are not held as halos")
            halo_checks += 1
    if dom.is_root:
        print(f"OK invariants ranks={dom.size} steps={steps} skew={skew:.3f} "
              f"after_rebuild={rebuilt_imbalance:.4f} rebuilds={dom.rebuilds} "
              f"halo_checks={halo_checks} final_imbalance={dom.imbalance:.4f}", flush=True)


def _skewed_tree(n):
    """Cuts across x every centimetre: the last rank owns all but a few lattice columns."""
    from solvers.sph import kdtree

    cuts = 0.01 * np.arange(1, n)
    inf = np.inf
    edges = np.concatenate([[-inf], cuts, [inf]])
    boxes = np.array([[edges[r], edges[r + 1], -inf, inf] for r in range(n)])
    k = np.arange(n - 1)
    return kdtree.KDTree(np.zeros(n - 1, np.int64), cuts, -1 - k,
                         np.where(k + 1 < n - 1, k + 1, -n), boxes, n)


def trigger(path):
    """A raised rebuild trigger (left by a rebuild that could not balance) falls back to the
    threshold as soon as the ranks are balanced, so a later skew is rebuilt at the plain rule."""
    from solvers.sph.mpi_domain import KDTreeDomain
    from solvers.sph.solver import Simulation

    dom = KDTreeDomain(rebalance_threshold=1.1)
    sim = Simulation.from_particle_file(path, domain=dom)
    s = sim.state
    _check(dom.imbalance <= 1.1 and dom._trigger == 1.1, "the start is balanced")
    dom._trigger = 5.0                       # as after a rebuild that could not get below 1.1
    dom.migrate(s)
    _check(dom._trigger == 1.1, f"trigger {dom._trigger} did not fall back when balanced")
    dom.tree = _skewed_tree(dom.size)
    dom._move(s, everything=True)
    c = dom._fluid_counts()
    skew = float(c.max() / c.mean())
    _check(1.1 < skew < 5.0, f"skew {skew} must lie between the threshold and the old trigger")
    dom.migrate(s)
    _check(dom.rebuilds == 1 and dom.imbalance <= 1.1,
           f"rebuilds {dom.rebuilds}, imbalance {dom.imbalance} after a skew of {skew}")
    if dom.is_root:
        print(f"OK trigger ranks={dom.size} skew={skew:.3f} after={dom.imbalance:.4f}", flush=True)


def edge():
    from solvers.sph.kdtree import KDTree
    from solvers.sph.mpi_domain import KDTreeDomain
    from solvers.sph.state import ParticleState

    dom = KDTreeDomain()
    _check(dom.size == 2, "edge runs on 2 ranks")
    h = 0.013
    skin = 0.2 * h
    dom.radius = 2 * h + skin
    inf = np.inf
    dom.tree = KDTree(np.array([0]), np.array([0.0]), np.array([-1]), np.array([-2]),
                      np.array([[-inf, 0.0, -inf, inf], [0.0, inf, -inf, inf]]), 2)
    if dom.rank == 0:
        x = np.array([-2 * h, -dom.radius, -np.nextafter(dom.radius, inf), -0.5])
    else:
        x = np.array([0.1])
    n = x.size
    st = ParticleState.from_arrays({"x": x, "y": np.zeros(n), "z": np.zeros(n), "vx": np.zeros(n),
                                    "vy": np.zeros(n), "vz": np.zeros(n), "rho": np.full(n, 1000.0),
                                    "mass": np.ones(n), "kind": np.zeros(n, np.int8)},
                                   pid=np.arange(n) + 10 * dom.rank)
    dom.exchange_halos(st, refresh=False)
    if dom.rank == 1:
        got = sorted(st.pid[st.halo == 1].tolist())
        _check(got == [0, 1], f"halos received {got}, expected [0, 1] (at 2h and at the radius)")
        _check(np.array_equal(st.x[st.halo == 1], [-2 * h, -dom.radius]), "halo positions")
    ok = dom.comm.allreduce(1, op=dom.MPI.SUM)
    if dom.rank == 0:
        print(f"OK edge ranks={ok}", flush=True)


def fail():
    from mpi4py import MPI

    comm = MPI.COMM_WORLD
    if comm.Get_rank() == 1:
        raise ValueError("rank 1 failed on purpose")
    comm.Barrier()  # would wait forever without the abort


if __name__ == "__main__":
    mode = sys.argv[1]
    if mode == "case":
        build_case(sys.argv[2])
    elif mode == "outflow":
        build_outflow_case(sys.argv[2])
    elif mode == "sparse":
        build_sparse_case(sys.argv[2])
    elif mode == "invariants":
        invariants(sys.argv[2], int(sys.argv[3]))
    elif mode == "edge":
        edge()
    elif mode == "trigger":
        trigger(sys.argv[2])
    elif mode == "fail":
        fail()
    else:
        raise SystemExit(f"unknown mode {mode}")
