"""The CUDA backend (numba-cuda): the particle state lives on one GPU for the whole run.

One thread per particle walks the cells within ``reach`` of its own and sums the pair terms of
:mod:`solvers.sph.physics` (:func:`~solvers.sph.physics.fluid_pair`,
:func:`~solvers.sph.physics.boundary_pair_continuity`) and the wall treatments of
:mod:`solvers.sph.boundaries` (:func:`~solvers.sph.boundaries.adami_target`,
:func:`~solvers.sph.boundaries.mdbc_target`): the same numba functions the CPU loops inline,
compiled here as device functions (numba-cuda compiles a CPU ``@njit`` function called from a kernel
for the device), so the two backends cannot drift apart. Every neighbour is visited in the CPU's
order (rows of cells z, y, then particles), so in double precision the sums agree with the CPU's to
the rounding of its fastmath reassociation.

On the device every step: the cell sort (cell of each particle and the per-cell counts with atomics,
an inclusive scan of the counts, a fill with atomics and an insertion sort within each cell by the
previous index, which makes it the CPU's stable counting sort), the permutation of the state, the
boundary densities, the rates, the predictor and corrector, and the reductions (time-step limits,
half-step motion, sanity checks, diagnostics: a tree in shared memory per block, one atomic per
block). Only scalars cross to the host per step; the arrays cross in :meth:`CUDABackend.to_host`
(frames, checkpoints, probes, loads, error messages) and :meth:`CUDABackend.from_host` (start,
removal, restart). MPI, one GPU per rank (:func:`select_device`): the halo refresh before the
second evaluation and after the wall densities moves only the halo rows, gathered and scattered on
the device (:meth:`CUDABackend.pack_rows`, :meth:`CUDABackend.unpack_rows`); migration and the new
halo copies at the start of a step download the fields the decomposition decides by (x, y, kind,
halo: 18 of the 74 bytes of a particle) and the rows that leave, and keep and append on the device
(:meth:`CUDABackend.fetch`, :meth:`CUDABackend.keep`, :meth:`CUDABackend.append`). The open
boundaries work the same way: the particles near their zones are found and compacted on the device
(:meth:`CUDABackend.rows_in_bands`), only their rows cross to the host and back, and removal and
creation are a keep and an append on the device.

``precision``: ``double`` (float64 state) or ``single`` (float32 state, positions included, and
float32 constants; numba types Python float literals as float64, so the pair arithmetic is mixed and
single halves the memory and the memory traffic rather than every flop). The sums accumulate in
float64 in both.

Tests run on numba's CUDA simulator (``NUMBA_ENABLE_CUDASIM=1``; the suite sets it unless told
otherwise, ``tests/conftest.py``); on a machine with a GPU, ``NUMBA_ENABLE_CUDASIM=0 pytest -m cuda``
runs them on the device.
"""

from __future__ import annotations

import logging
import math
import os

import numba
import numpy as np

from .. import boundaries as B
from .. import kernels as K
from .. import physics as P
from ..params import BOUNDARY_METHODS
from ..physics import BOUNDARY, FLUID
from ..state import PRIMARY, unpack_rows

try:
    from numba import cuda
except ImportError:  # numba-cuda not installed
    cuda = None

if numba.config.ENABLE_CUDASIM:
    # the simulator runs kernels as Python and cannot pass its arrays to compiled CPU functions:
    # the kernels call the same functions' Python source there (a real device compiles them)
    import types

    def _python_of(module):
        ns = types.SimpleNamespace()
        for name in dir(module):
            v = getattr(module, name)
            setattr(ns, name, getattr(v, "py_func", v))
        return ns

    B, K, P = _python_of(B), _python_of(K), _python_of(P)

log = logging.getLogger("solvers.sph")

# threads per block: the simulator runs every thread as a Python thread, so it gets small blocks
# (a power of 2; TSUNAMICITY_CUDA_TPB sets it, for tuning on a device)
TPB = int(os.environ.get("TSUNAMICITY_CUDA_TPB", 8 if numba.config.ENABLE_CUDASIM else 128))
if TPB < 1 or TPB & (TPB - 1):
    raise ValueError(f"TSUNAMICITY_CUDA_TPB={TPB}: threads per block must be a power of 2")
SCAN_CHUNK = 32  # entries per thread of the cell-count scan
RED_CH = 8  # values per thread of the reductions (then a tree per block, one atomic per block)
PRECISIONS = {"double": np.float64, "single": np.float32}
FLOAT_FIELDS = tuple(k for k, dt in PRIMARY.items() if dt is np.float64)
WORK_FLOATS = ("x0", "y0", "z0", "vx0", "vy0", "vz0", "rho0", "ax", "ay", "az", "drho",
               "xsx", "xsy", "xsz", "pr2")
INSTALL_HINT = ("install the GPU extra (pip install -e '.[gpu]', numba-cuda) on a machine with an "
                "NVIDIA driver, or run --backend cpu")


def available() -> bool:
    """True where the CUDA backend can run: numba-cuda present and a device (or the simulator)."""
    return cuda is not None and (numba.config.ENABLE_CUDASIM or cuda.is_available())


# the rank's index on its node, as the common MPI launchers and SLURM set it
LOCAL_RANK_VARIABLES = ("MPI_LOCALRANKID", "OMPI_COMM_WORLD_LOCAL_RANK", "SLURM_LOCALID",
                        "PMI_LOCAL_RANK")


def local_rank() -> int:
    """This process's index among the ranks of its node (0 outside MPI)."""
    for k in LOCAL_RANK_VARIABLES:
        if os.environ.get(k, "").isdigit():
            return int(os.environ[k])
    return 0


def select_device() -> int:
    """One GPU per rank: the rank with node-local index i takes GPU i mod (GPUs on the node);
    ``CUDA_VISIBLE_DEVICES`` narrows the choice as usual. Returns the device index."""
    if numba.config.ENABLE_CUDASIM:
        return 0
    ndev = len(cuda.gpus)
    dev = local_rank() % ndev
    cuda.select_device(dev)
    return dev


def device_name() -> str:
    """The device this process runs on, in words (for the run log)."""
    if numba.config.ENABLE_CUDASIM:
        return "numba's CUDA simulator"
    dev = cuda.get_current_device()
    name = dev.name.decode() if isinstance(dev.name, bytes) else str(dev.name)
    return f"GPU {dev.id} ({name}, compute capability {dev.compute_capability[0]}." \
           f"{dev.compute_capability[1]}), node-local rank {local_rank()}"


def _blocks(n: int, tpb: int = TPB) -> int:
    return (n + tpb - 1) // tpb


if cuda is not None:
    f8 = numba.float64
    i4 = numba.int32

    # ------------------------------------------------------------------ block reductions
    @cuda.jit(device=True, inline="always")
    def _tree(sh, t, ops):
        """Reduce the rows of the shared array ``sh`` (rows x TPB) over the block in one tree
        (log2 TPB levels): row q by ``ops[q]`` (0 sum, 1 max, 2 min); the results in sh[:, 0]."""
        s = TPB // 2
        while s > 0:
            cuda.syncthreads()
            if t < s:
                for q in range(len(ops)):
                    a = sh[q, t]
                    b = sh[q, t + s]
                    op = ops[q]
                    sh[q, t] = a + b if op == 0 else (max(a, b) if op == 1 else min(a, b))
            s //= 2
        cuda.syncthreads()

    @cuda.jit(device=True, inline="always")
    def _publish(sh, t, ops, out):
        """One atomic per block and row: the block's results of :func:`_tree` into ``out``."""
        if t == 0:
            for q in range(len(ops)):
                if ops[q] == 0:
                    cuda.atomic.add(out, q, sh[q, 0])
                elif ops[q] == 1:
                    cuda.atomic.max(out, q, sh[q, 0])
                else:
                    cuda.atomic.min(out, q, sh[q, 0])

    # ------------------------------------------------------------------ small utilities
    @cuda.jit
    def _k_zero3(a, b, c):
        i = cuda.grid(1)
        if i < a.shape[0]:
            a[i] = 0
        if i < b.shape[0]:
            b[i] = 0
        if i < c.shape[0]:
            c[i] = 0

    @cuda.jit
    def _k_gather_state(perm, x, y, z, vx, vy, vz, rho, mass, kind, pid, halo,
                        nx, ny, nz, nvx, nvy, nvz, nrho, nmass, nkind, npid, nhalo):
        """The state reordered by the sort's permutation (new[i] = old[perm[i]]), every field in
        one launch."""
        i = cuda.grid(1)
        if i < perm.shape[0]:
            j = perm[i]
            nx[i] = x[j]
            ny[i] = y[j]
            nz[i] = z[j]
            nvx[i] = vx[j]
            nvy[i] = vy[j]
            nvz[i] = vz[j]
            nrho[i] = rho[j]
            nmass[i] = mass[j]
            nkind[i] = kind[j]
            npid[i] = pid[j]
            nhalo[i] = halo[j]

    @cuda.jit
    def _k_copy(src, dst):
        i = cuda.grid(1)
        if i < src.shape[0]:
            dst[i] = src[i]

    @cuda.jit
    def _k_copy_to(src, dst, offset):
        """dst[offset + i] = src[i] (appending rows)."""
        i = cuda.grid(1)
        if i < src.shape[0]:
            dst[offset + i] = src[i]

    @cuda.jit
    def _k_take_col(src, idx, out, col):
        """out[k, col] = src[idx[k]]: a column of the MPI rows (float64)."""
        k = cuda.grid(1)
        if k < idx.shape[0]:
            out[k, col] = src[idx[k]]

    @cuda.jit
    def _k_put_col(dst, idx, rows, col):
        k = cuda.grid(1)
        if k < idx.shape[0]:
            dst[idx[k]] = rows[k, col]

    @cuda.jit
    def _k_take(src, idx, out):
        k = cuda.grid(1)
        if k < idx.shape[0]:
            out[k] = src[idx[k]]

    @cuda.jit
    def _k_put(dst, idx, vals):
        k = cuda.grid(1)
        if k < idx.shape[0]:
            dst[idx[k]] = vals[k]

    @cuda.jit
    def _k_in_bands(x, y, halo, bands, flag):
        """flag[i] = 1 for an own particle inside any band (rows of
        :func:`solvers.sph.state.rows_in_bands`), else 0."""
        i = cuda.grid(1)
        if i < x.shape[0]:
            f = 0
            if halo[i] == 0:
                for b in range(bands.shape[0]):
                    ox = x[i] - bands[b, 0]
                    oy = y[i] - bands[b, 1]
                    sp = ox * bands[b, 2] + oy * bands[b, 3]
                    lp = ox * bands[b, 4] + oy * bands[b, 5]
                    if bands[b, 6] <= sp <= bands[b, 7] and bands[b, 8] <= lp <= bands[b, 9]:
                        f = 1
            flag[i] = f

    @cuda.jit
    def _k_compact(scan, out):
        """out[scan[i] - 1] = i where the inclusive scan of 0/1 flags steps up at i (the flagged
        indices, ascending)."""
        i = cuda.grid(1)
        if i < scan.shape[0]:
            prev = scan[i - 1] if i > 0 else 0
            if scan[i] != prev:
                out[scan[i] - 1] = i

    # ------------------------------------------------------------------ the cell sort
    @cuda.jit
    def _k_cell_count(x, y, z, ox, oy, oz, inv_s, ncx, ncy, ncz, kind, cell, count, fluid_count):
        """cell[i], and count[c + 1] / fluid_count[c + 1] incremented per particle / fluid one."""
        i = cuda.grid(1)
        if i < x.shape[0]:
            c = K.cell_of(x[i], y[i], z[i], ox, oy, oz, inv_s, ncx, ncy, ncz)
            cell[i] = c
            cuda.atomic.add(count, c + 1, 1)
            if kind[i] == FLUID:
                cuda.atomic.add(fluid_count, c + 1, 1)

    @cuda.jit
    def _k_cell_index(x, y, z, ox, oy, oz, inv_s, ncx, ncy, ncz, cell):
        i = cuda.grid(1)
        if i < x.shape[0]:
            cell[i] = K.cell_of(x[i], y[i], z[i], ox, oy, oz, inv_s, ncx, ncy, ncz)

    @cuda.jit
    def _k_scan_chunks(a, n, sums):
        """Inclusive scan of each chunk of SCAN_CHUNK entries of ``a`` by one thread, the chunk
        totals to ``sums`` (a thread walks its chunk sequentially, so its cache lines are read once;
        no barrier)."""
        c = cuda.grid(1)
        lo = c * SCAN_CHUNK
        if lo >= n:
            return
        acc = 0
        for i in range(lo, min(lo + SCAN_CHUNK, n)):
            acc += a[i]
            a[i] = acc
        sums[c] = acc

    @cuda.jit
    def _k_add_chunk_offsets(a, n, sums):
        i = cuda.grid(1)
        c = i // SCAN_CHUNK
        if c > 0 and i < n:
            a[i] += sums[c - 1]

    @cuda.jit
    def _k_fill_cells(cell, cell_start, fill, perm):
        i = cuda.grid(1)
        if i < cell.shape[0]:
            c = cell[i]
            slot = cuda.atomic.add(fill, c, 1)
            perm[cell_start[c] + slot] = i

    @cuda.jit
    def _k_per_cell(cell_start, perm, fluid_before, ncx, ncy, ncz, reach, near):
        """Per cell: its particles put in the order of their previous index (insertion sort; the
        atomics of the fill leave them in any order, the CPU's stable counting sort in ascending
        order), and ``near[c] = 1`` when a cell within ``reach`` holds fluid (the gather form of
        :func:`solvers.sph.kernels.mark_fluid_neighbourhood`)."""
        c = cuda.grid(1)
        if c >= near.shape[0]:
            return
        lo = cell_start[c]
        hi = cell_start[c + 1]
        for k in range(lo + 1, hi):
            v = perm[k]
            m = k - 1
            while m >= lo and perm[m] > v:
                perm[m + 1] = perm[m]
                m -= 1
            perm[m + 1] = v
        ix = c % ncx
        t = c // ncx
        iy = t % ncy
        iz = t // ncy
        x_lo = max(ix - reach, 0)
        x_hi = min(ix + reach, ncx - 1)
        found = 0
        for kz in range(max(iz - reach, 0), min(iz + reach, ncz - 1) + 1):
            for ky in range(max(iy - reach, 0), min(iy + reach, ncy - 1) + 1):
                base = (kz * ncy + ky) * ncx
                if fluid_before[base + x_hi + 1] != fluid_before[base + x_lo]:
                    found = 1
        near[c] = found

    # ------------------------------------------------------------------ rates
    @cuda.jit
    def _k_tait_pr2(rho, inv_rho0, b_coef, gamma, pr2):
        i = cuda.grid(1)
        if i < rho.shape[0]:
            pr2[i] = P.tait_pr2(rho[i], inv_rho0, b_coef, gamma)

    @cuda.jit
    def _k_rates(x, y, z, vx, vy, vz, rho, pr2, mass, kind, halo, pid, slot, normal, cell,
                 cell_start, fluid_before, near_fluid, ncx, ncy, ncz, reach, C, ax, ay, az, drho,
                 xsx, xsy, xsz):
        """One thread per target; the sums of :func:`solvers.sph.kernels.compute_rates`."""
        i = cuda.grid(1)
        if i >= x.shape[0] or halo[i] != 0:
            return
        c = cell[i]
        is_fluid = kind[i] == FLUID
        if not is_fluid:
            ax[i] = 0.0
            ay[i] = 0.0
            az[i] = 0.0
            xsx[i] = 0.0
            xsy[i] = 0.0
            xsz[i] = 0.0
            if near_fluid[c] == 0 or C.dbc == 0.0 or kind[i] != BOUNDARY:
                drho[i] = 0.0
                return
        ix = c % ncx
        t = c // ncx
        iy = t % ncy
        iz = t // ncy
        x_lo = max(ix - reach, 0)
        x_hi = min(ix + reach, ncx - 1)
        y_lo = max(iy - reach, 0)
        y_hi = min(iy + reach, ncy - 1)
        z_lo = max(iz - reach, 0)
        z_hi = min(iz + reach, ncz - 1)
        xi = x[i]
        yi = y[i]
        zi = z[i]
        h4 = C.h4
        if not is_fluid:
            d = 0.0
            for kz in range(z_lo, z_hi + 1):
                for ky in range(y_lo, y_hi + 1):
                    base = (kz * ncy + ky) * ncx
                    if fluid_before[base + x_hi + 1] == fluid_before[base + x_lo]:
                        continue
                    for j in range(cell_start[base + x_lo], cell_start[base + x_hi + 1]):
                        dx = xi - x[j]
                        dy = yi - y[j]
                        dz = zi - z[j]
                        r2 = dx * dx + dy * dy + dz * dz
                        if r2 < h4 and r2 > 0.0:
                            d += P.boundary_pair_continuity(dx, dy, dz, vx[j], vy[j], vz[j],
                                                            mass[j], C)
            drho[i] = P.boundary_rate(d, C)
            return
        vxi = vx[i]
        vyi = vy[i]
        vzi = vz[i]
        rhoi = rho[i]
        pri = pr2[i]
        sax = 0.0
        say = 0.0
        saz = 0.0
        sd = 0.0
        sdd = 0.0
        sxx = 0.0
        sxy = 0.0
        sxz = 0.0
        gcx = 0.0
        gcy = 0.0
        gcz = 0.0
        divr = 0.0
        for kz in range(z_lo, z_hi + 1):
            for ky in range(y_lo, y_hi + 1):
                base = (kz * ncy + ky) * ncx
                for j in range(cell_start[base + x_lo], cell_start[base + x_hi + 1]):
                    dx = xi - x[j]
                    dy = yi - y[j]
                    dz = zi - z[j]
                    r2 = dx * dx + dy * dy + dz * dz
                    if r2 < h4 and r2 > 0.0:
                        if C.shift_ah != 0.0:
                            qx, qy, qz, qd = P.shifting_pair(dx, dy, dz, r2, mass[j], rho[j], C)
                            gcx += qx
                            gcy += qy
                            gcz += qz
                            divr += qd
                        tx, ty, tz, td, tdd, tsx, tsy, tsz = P.fluid_pair(
                            dx, dy, dz, r2, vxi - vx[j], vyi - vy[j], vzi - vz[j], mass[j], rhoi,
                            rho[j], pri, pr2[j], kind[j] == FLUID, C)
                        if C.wall_pass != 0.0 and kind[j] == BOUNDARY:
                            sj = slot[pid[j]]
                            if sj >= 0:
                                wx, wy, wz = P.wall_normal_pair(
                                    dx, dy, dz, r2, vxi - vx[j], vyi - vy[j], vzi - vz[j],
                                    mass[j], rhoi, rho[j], normal[sj, 0], normal[sj, 1],
                                    normal[sj, 2], C)
                                tx += wx
                                ty += wy
                                tz += wz
                                if C.cf_w != 0.0:
                                    wx, wy, wz = P.wall_friction_pair(
                                        r2, vxi - vx[j], vyi - vy[j], vzi - vz[j], mass[j],
                                        rho[j], normal[sj, 0], normal[sj, 1], normal[sj, 2], C)
                                    tx += wx
                                    ty += wy
                                    tz += wz
                        sax += tx
                        say += ty
                        saz += tz
                        sd += td
                        sdd += tdd
                        sxx += tsx
                        sxy += tsy
                        sxz += tsz
        a_x, a_y, a_z, d_rho, s_x, s_y, s_z = P.fluid_rates(sax, say, saz, sd, sdd, sxx, sxy, sxz, C)
        if C.shift_ah != 0.0:
            ux, uy, uz = P.shifting_velocity(gcx, gcy, gcz, divr,
                                             math.sqrt(vxi * vxi + vyi * vyi + vzi * vzi), C)
            s_x += ux
            s_y += uy
            s_z += uz
        ax[i] = a_x
        ay[i] = a_y
        az[i] = a_z
        drho[i] = d_rho
        xsx[i] = s_x
        xsy[i] = s_y
        xsz[i] = s_z

    @cuda.jit
    def _k_adami(x, y, z, rho, mass, kind, halo, cell_start, fluid_before, near_fluid, ncx, ncy,
                 ncz, ox, oy, oz, inv_cs, reach, C, rho_min, count):
        i = cuda.grid(1)
        if i >= x.shape[0] or halo[i] != 0 or kind[i] != BOUNDARY:
            return
        rb, e = B.adami_target(i, x, y, z, rho, mass, kind, cell_start, fluid_before, near_fluid,
                               ncx, ncy, ncz, ox, oy, oz, inv_cs, reach, C, rho_min)
        rho[i] = rb
        if e:
            cuda.atomic.add(count, 0, e)

    @cuda.jit
    def _k_mdbc(x, y, z, rho, mass, kind, halo, pid, slot, wall, cell_start, fluid_before,
                near_fluid, ncx, ncy, ncz, ox, oy, oz, inv_cs, reach, C, is2d, extrapolation,
                rho_min, count):
        i = cuda.grid(1)
        if i >= x.shape[0] or halo[i] != 0 or kind[i] != BOUNDARY:
            return
        A = cuda.local.array((4, 5), f8)
        changed, rb, fb = B.mdbc_target(
            i, x, y, z, rho, mass, kind, pid, slot, wall, cell_start, fluid_before, near_fluid,
            ncx, ncy, ncz, ox, oy, oz, inv_cs, reach, C, is2d, extrapolation, rho_min, A)
        if changed:
            rho[i] = rb
        if fb:
            cuda.atomic.add(count, 0, fb)

    # ------------------------------------------------------------------ integration
    @cuda.jit
    def _k_predictor(dt, x, y, z, vx, vy, vz, rho, kind, halo, x0, y0, z0, vx0, vy0, vz0, rho0s,
                     ax, ay, az, drho, xsx, xsy, xsz, rho_floor_b, out):
        """:func:`solvers.sph.kernels.predict_particle` for RED_CH particles per thread
        (coalesced: k TPB apart); the largest squared motion to out[0]."""
        sh = cuda.shared.array((1, TPB), f8)
        t = cuda.threadIdx.x
        first = cuda.blockIdx.x * TPB * RED_CH + t
        hd = 0.5 * dt
        dmax = 0.0
        for k in range(RED_CH):
            i = first + k * TPB
            if i < x.shape[0] and halo[i] == 0:
                dmax = max(dmax, K.predict_particle(i, hd, x, y, z, vx, vy, vz, rho, kind, x0, y0,
                                                    z0, vx0, vy0, vz0, rho0s, ax, ay, az, drho,
                                                    xsx, xsy, xsz, rho_floor_b))
        sh[0, t] = dmax
        _tree(sh, t, (1,))
        _publish(sh, t, (1,), out)

    @cuda.jit
    def _k_corrector(dt, x, y, z, vx, vy, vz, rho, kind, halo, x0, y0, z0, vx0, vy0, vz0, rho0s,
                     ax, ay, az, drho, xsx, xsy, xsz, rho_floor_b):
        """:func:`solvers.sph.kernels.correct_particle`."""
        i = cuda.grid(1)
        if i < x.shape[0] and halo[i] == 0:
            K.correct_particle(i, dt, x, y, z, vx, vy, vz, rho, kind, x0, y0, z0, vx0, vy0, vz0,
                               rho0s, ax, ay, az, drho, xsx, xsy, xsz, rho_floor_b)

    # ------------------------------------------------------------------ reductions
    # RED_CH values per thread, k TPB apart (coalesced), then one tree per block over every
    # quantity at once and one atomic per block and quantity
    BOUNDS_OPS = (2, 2, 2, 1, 1, 1)
    LIMIT_OPS = (1, 1, 1)
    SUM_OPS = (0, 1, 0, 0)

    @cuda.jit
    def _k_bounds(x, y, z, out):
        """out[0:3] = min of x, y, z; out[3:6] = max (every particle held)."""
        sh = cuda.shared.array((6, TPB), f8)
        t = cuda.threadIdx.x
        first = cuda.blockIdx.x * TPB * RED_CH + t
        for q in range(3):
            sh[q, t] = np.inf
            sh[q + 3, t] = -np.inf
        for k in range(RED_CH):
            i = first + k * TPB
            if i < x.shape[0]:
                sh[0, t] = min(sh[0, t], x[i])
                sh[1, t] = min(sh[1, t], y[i])
                sh[2, t] = min(sh[2, t], z[i])
                sh[3, t] = max(sh[3, t], x[i])
                sh[4, t] = max(sh[4, t], y[i])
                sh[5, t] = max(sh[5, t], z[i])
        _tree(sh, t, BOUNDS_OPS)
        _publish(sh, t, BOUNDS_OPS, out)

    @cuda.jit
    def _k_step_limits(vx, vy, vz, rho, ax, ay, az, kind, halo, out):
        """out[0] max v^2, out[1] max |a|^2, out[2] max rho over own fluid particles."""
        sh = cuda.shared.array((3, TPB), f8)
        t = cuda.threadIdx.x
        first = cuda.blockIdx.x * TPB * RED_CH + t
        v2 = 0.0
        a2 = 0.0
        rmax = 0.0
        for k in range(RED_CH):
            i = first + k * TPB
            if i < vx.shape[0] and halo[i] == 0 and kind[i] == FLUID:
                v2 = max(v2, vx[i] * vx[i] + vy[i] * vy[i] + vz[i] * vz[i])
                a2 = max(a2, ax[i] * ax[i] + ay[i] * ay[i] + az[i] * az[i])
                rmax = max(rmax, rho[i])
        sh[0, t] = v2
        sh[1, t] = a2
        sh[2, t] = rmax
        _tree(sh, t, LIMIT_OPS)
        _publish(sh, t, LIMIT_OPS, out)

    @cuda.jit
    def _k_fluid_sums(vx, vy, vz, mass, kind, halo, out):
        """out[0] += kinetic energy, out[1] max v^2, out[2] += mass, out[3] += count."""
        sh = cuda.shared.array((4, TPB), f8)
        t = cuda.threadIdx.x
        first = cuda.blockIdx.x * TPB * RED_CH + t
        ke = 0.0
        v2m = 0.0
        m = 0.0
        cnt = 0.0
        for k in range(RED_CH):
            i = first + k * TPB
            if i < vx.shape[0] and halo[i] == 0 and kind[i] == FLUID:
                v2 = vx[i] * vx[i] + vy[i] * vy[i] + vz[i] * vz[i]
                ke += 0.5 * mass[i] * v2
                v2m = max(v2m, v2)
                m += mass[i]
                cnt += 1.0
        sh[0, t] = ke
        sh[1, t] = v2m
        sh[2, t] = m
        sh[3, t] = cnt
        _tree(sh, t, SUM_OPS)
        _publish(sh, t, SUM_OPS, out)

    @cuda.jit
    def _k_first_bad(x, y, z, vx, vy, vz, rho, kind, halo, vmax2, rho_lo, rho_hi, out):
        """out[0] = min index of an own particle that fails the checks of
        :func:`solvers.sph.kernels.first_bad`."""
        i = cuda.grid(1)
        if i >= x.shape[0] or halo[i] != 0:
            return
        s = x[i] + y[i] + z[i] + vx[i] + vy[i] + vz[i] + rho[i]
        bad = not math.isfinite(s)
        if not (rho[i] >= rho_lo and rho[i] <= rho_hi):
            bad = True
        if kind[i] == FLUID and vx[i] * vx[i] + vy[i] * vy[i] + vz[i] * vz[i] > vmax2:
            bad = True
        if bad:
            cuda.atomic.min(out, 0, i)

    @cuda.jit
    def _k_outside(x, y, z, kind, halo, lo0, lo1, lo2, hi0, hi1, hi2, flag, count):
        i = cuda.grid(1)
        if i >= x.shape[0]:
            return
        f = 0
        if halo[i] == 0 and kind[i] == FLUID:
            if (x[i] < lo0 or x[i] > hi0 or y[i] < lo1 or y[i] > hi1
                    or z[i] < lo2 or z[i] > hi2):
                f = 1
                cuda.atomic.add(count, 0, 1)
        flag[i] = f


class CUDABackend:
    """Particle state on one GPU, numba-cuda kernels (arguments as :class:`CPUBackend`'s, plus
    ``precision``: ``double`` or ``single``)."""

    name = "cuda"

    def __init__(self, *, consts, rho0: float, b_coef: float, gamma: float, reach: int,
                 boundary_mode: int, mdbc_extrapolation: int, rho_floor_b: float, dim: int,
                 precision: str = "double"):
        if not available():
            why = "numba-cuda is not installed" if cuda is None else "numba-cuda finds no GPU"
            raise RuntimeError(f"SPH backend 'cuda': no CUDA device here ({why}) -- fix: "
                               f"{INSTALL_HINT}")
        if precision not in PRECISIONS:
            raise ValueError(f"precision={precision!r}: choose one of {list(PRECISIONS)}")
        self.device = select_device()
        log.info("SPH backend cuda: %s, %s precision, %d threads per block", device_name(),
                 precision, TPB)
        self.precision = precision
        self.ftype = PRECISIONS[precision]
        cast = self.ftype
        self.consts = consts if precision == "double" else type(consts)(
            *(cast(v) for v in consts))
        self.rho0, self.b_coef, self.gamma = float(rho0), float(b_coef), float(gamma)
        self.reach = int(reach)
        self.boundary_mode = int(boundary_mode)
        self.mdbc_extrapolation = int(mdbc_extrapolation)
        self.rho_floor_b = float(rho_floor_b)
        self.dim = int(dim)
        self.n = 0
        self.d = {}            # PRIMARY fields on the device
        self.w = {}            # the step's scratch arrays on the device
        self.swap = {}         # the sort's gather target of every field (swapped with it)
        self.cellbuf = {}      # cell arrays of the grid's size
        self.dirty = False     # device state newer than the host arrays
        self.grid = None
        self.origin = None
        self.inv_cell = None
        self._walls = None     # (walls object, slot, wall) on the device
        self._wall_normals = None  # (walls object, slot, unit normals) on the device
        self._no_normals = None
        self._red = cuda.device_array(8, np.float64)
        self._ired = cuda.device_array(2, np.int32)
        self._host_cells = None

    # ------------------------------------------------------------------ host arrays
    def _dtype(self, k):
        return self.ftype if PRIMARY[k] is np.float64 else PRIMARY[k]

    def from_host(self, state) -> None:
        for k in PRIMARY:
            self.d[k] = cuda.to_device(np.ascontiguousarray(getattr(state, k), self._dtype(k)))
        self._resize(state.n)
        self.dirty = False

    def _resize(self, n: int) -> None:
        """Scratch and sort buffers for ``n`` particles (kept when the count is unchanged: the
        predictor's t^n copies must survive a halo refresh)."""
        if n != self.n or not self.w:
            self.n = n
            self.w = {k: cuda.device_array(max(n, 1), self.ftype) for k in WORK_FLOATS}
            self.w["cell"] = cuda.device_array(max(n, 1), np.int32)
            self.w["perm"] = cuda.device_array(max(n, 1), np.int32)
            self.swap = {k: cuda.device_array(max(n, 1), self._dtype(k)) for k in PRIMARY}
        self._host_cells = None

    # MPI migration and new halo copies, where the state lives: the host learns the decision fields
    # (fetch) and the received rows; the device keeps and appends; the host's other fields stay
    # stale (dirty) until to_host
    def fetch(self, state, fields) -> None:
        for k in fields:
            setattr(state, k, self.d[k].copy_to_host().astype(PRIMARY[k], copy=False))

    def keep(self, state, mask) -> None:
        idx = np.flatnonzero(mask).astype(np.int32)
        state.keep(mask)
        m = idx.size
        old = [self.d[k] for k in PRIMARY]
        new = [cuda.device_array(max(m, 1), self._dtype(k)) for k in PRIMARY]
        if m:
            _k_gather_state[_blocks(m), TPB](cuda.to_device(idx), *old, *new)
        for k, a in zip(PRIMARY, new):
            self.d[k] = a[:m]
        self._resize(m)
        self.dirty = True

    def append(self, state, new: dict) -> None:
        n = self.n
        m = int(np.size(new["x"]))
        state.append(new)
        for k in PRIMARY:
            a = cuda.device_array(n + m, self._dtype(k))
            if n:
                _k_copy[_blocks(n), TPB](self.d[k], a)
            if m:
                _k_copy_to[_blocks(m), TPB](cuda.to_device(np.ascontiguousarray(
                    new[k], self._dtype(k))), a, n)
            self.d[k] = a
        self._resize(n + m)
        self.dirty = True

    def to_host(self, state) -> None:
        if not self.dirty:
            return
        for k, dt in PRIMARY.items():
            setattr(state, k, self.d[k].copy_to_host().astype(dt, copy=False))
        self.dirty = False

    def device_bytes(self) -> float:
        """Bytes of device memory per particle held (state, its sort buffer, scratch; the cell
        arrays, which scale with the grid, not counted)."""
        arrays = list(self.d.values()) + list(self.w.values()) + list(self.swap.values())
        return sum(a.nbytes for a in arrays) / max(self.n, 1)

    # ------------------------------------------------------------------ cells
    def bounds(self, state):
        init = np.array([np.inf] * 3 + [-np.inf] * 3 + [0.0, 0.0])
        self._red.copy_to_device(init)
        d = self.d
        _k_bounds[_blocks(self.n, TPB * RED_CH), TPB](d["x"], d["y"], d["z"], self._red)
        r = self._red.copy_to_host()
        return r[:3].copy(), r[3:6].copy()

    def _cell_arrays(self, ncells):
        cb = self.cellbuf
        if cb.get("ncells") != ncells:
            cb.clear()
            cb["ncells"] = ncells
            cb["start"] = cuda.device_array(ncells + 1, np.int32)
            cb["fluid"] = cuda.device_array(ncells + 1, np.int32)
            cb["fill"] = cuda.device_array(ncells, np.int32)
            cb["near"] = cuda.device_array(ncells, np.uint8)
        return cb

    def _inclusive_scan(self, a, n):
        """In place: chunks scanned, the chunk totals scanned (recursively), offsets added."""
        nchunks = _blocks(n, SCAN_CHUNK)
        sums = cuda.device_array(nchunks, np.int32)
        _k_scan_chunks[_blocks(nchunks), TPB](a, n, sums)
        if nchunks > 1:
            self._inclusive_scan(sums, nchunks)
            _k_add_chunk_offsets[_blocks(n), TPB](a, n, sums)

    def sort(self, state, origin, counts, inv_cell, want_perm: bool = True):
        n = self.n
        ncx, ncy, ncz = (int(c) for c in counts)
        ncells = ncx * ncy * ncz
        cb = self._cell_arrays(ncells)
        d, w = self.d, self.w
        ox, oy, oz = (float(v) for v in origin)
        inv = float(inv_cell)
        _k_zero3[_blocks(ncells + 1), TPB](cb["start"], cb["fluid"], cb["fill"])
        if n:
            _k_cell_count[_blocks(n), TPB](d["x"], d["y"], d["z"], ox, oy, oz, inv, ncx, ncy, ncz,
                                           d["kind"], w["cell"], cb["start"], cb["fluid"])
        self._inclusive_scan(cb["start"], ncells + 1)
        self._inclusive_scan(cb["fluid"], ncells + 1)
        perm = w["perm"]
        if n:
            _k_fill_cells[_blocks(n), TPB](w["cell"], cb["start"], cb["fill"], perm)
        _k_per_cell[_blocks(ncells), TPB](cb["start"], perm, cb["fluid"], ncx, ncy, ncz,
                                          self.reach, cb["near"])
        if n:
            old = [d[k] for k in PRIMARY]
            new = [self.swap[k] for k in PRIMARY]
            _k_gather_state[_blocks(n), TPB](perm, *old, *new)
            for k, a, b in zip(PRIMARY, old, new):
                d[k], self.swap[k] = b, a
            _k_cell_index[_blocks(n), TPB](d["x"], d["y"], d["z"], ox, oy, oz, inv, ncx, ncy, ncz,
                                           w["cell"])
        self.grid, self.origin, self.inv_cell = (ncx, ncy, ncz), np.asarray(origin, float), inv
        self.dirty = True
        self._host_cells = None
        return perm.copy_to_host()[:n] if want_perm else None

    def cells(self) -> np.ndarray:
        if self._host_cells is None:
            self._host_cells = self.cellbuf["start"].copy_to_host()
        return self._host_cells

    def cell_order(self, state, origin, counts, inv_cell):
        """On the host (probes and loads after particles left, a rare path)."""
        from .cpu import host_cell_order

        self.to_host(state)
        return host_cell_order(state, origin, counts, inv_cell)

    # ------------------------------------------------------------------ rates
    def boundary_densities(self, state, walls) -> int:
        if self.n == 0:
            return 0
        d, cb = self.d, self.cellbuf
        ncx, ncy, ncz = self.grid
        ox, oy, oz = (float(v) for v in self.origin)
        rho_min = self.ftype(self.rho_floor_b)
        self._ired.copy_to_device(np.zeros(2, np.int32))
        if self.boundary_mode == BOUNDARY_METHODS["adami"]:
            _k_adami[_blocks(self.n), TPB](
                d["x"], d["y"], d["z"], d["rho"], d["mass"], d["kind"], d["halo"], cb["start"],
                cb["fluid"], cb["near"], ncx, ncy, ncz, ox, oy, oz, self.inv_cell, self.reach,
                self.consts, rho_min, self._ired)
        elif self.boundary_mode == BOUNDARY_METHODS["mdbc"]:
            if self._walls is None or self._walls[0] is not walls:
                self._walls = (walls, cuda.to_device(walls.slot),
                               cuda.to_device(np.ascontiguousarray(walls.wall, self.ftype)))
            _, slot, wall = self._walls
            _k_mdbc[_blocks(self.n), TPB](
                d["x"], d["y"], d["z"], d["rho"], d["mass"], d["kind"], d["halo"], d["pid"], slot,
                wall, cb["start"], cb["fluid"], cb["near"], ncx, ncy, ncz, ox, oy, oz,
                self.inv_cell, self.reach, self.consts, self.dim == 2, self.mdbc_extrapolation,
                rho_min, self._ired)
        else:
            return 0
        self.dirty = True
        return int(self._ired.copy_to_host()[0])

    def _normals(self, walls):
        """(slot, unit normals) of the wall table on the device, uploaded once per table."""
        if walls is None:
            if self._no_normals is None:
                self._no_normals = (cuda.to_device(np.full(1, -1, np.int32)),
                                    cuda.to_device(np.zeros((1, 3), self.ftype)))
            return self._no_normals
        if self._wall_normals is None or self._wall_normals[0] is not walls:
            self._wall_normals = (walls, cuda.to_device(walls.slot),
                                  cuda.to_device(np.ascontiguousarray(walls.normal, self.ftype)))
        return self._wall_normals[1:]

    def rates(self, state, walls=None) -> None:
        if self.n == 0:
            return
        d, w, cb = self.d, self.w, self.cellbuf
        C = self.consts
        _k_tait_pr2[_blocks(self.n), TPB](d["rho"], C.inv_rho0, C.b_coef, C.gamma, w["pr2"])
        ncx, ncy, ncz = self.grid
        slot, normal = self._normals(walls)
        _k_rates[_blocks(self.n), TPB](
            d["x"], d["y"], d["z"], d["vx"], d["vy"], d["vz"], d["rho"], w["pr2"], d["mass"],
            d["kind"], d["halo"], d["pid"], slot, normal, w["cell"], cb["start"], cb["fluid"],
            cb["near"], ncx, ncy, ncz,
            self.reach, C, w["ax"], w["ay"], w["az"], w["drho"], w["xsx"], w["xsy"], w["xsz"])

    def step_limits(self, state):
        self._red.copy_to_device(np.zeros(8))
        if self.n:
            d, w = self.d, self.w
            _k_step_limits[_blocks(self.n, TPB * RED_CH), TPB](d["vx"], d["vy"], d["vz"], d["rho"], w["ax"],
                                                 w["ay"], w["az"], d["kind"], d["halo"], self._red)
        r = self._red.copy_to_host()
        return float(r[0]), float(r[1]), float(r[2])

    # ------------------------------------------------------------------ integration
    def _integration_args(self):
        d, w = self.d, self.w
        return (d["x"], d["y"], d["z"], d["vx"], d["vy"], d["vz"], d["rho"], d["kind"], d["halo"],
                w["x0"], w["y0"], w["z0"], w["vx0"], w["vy0"], w["vz0"], w["rho0"],
                w["ax"], w["ay"], w["az"], w["drho"], w["xsx"], w["xsy"], w["xsz"])

    def predictor(self, state, dt: float) -> float:
        self._red.copy_to_device(np.zeros(8))
        if self.n:
            _k_predictor[_blocks(self.n, TPB * RED_CH), TPB](self.ftype(dt), *self._integration_args(),
                                               self.ftype(self.rho_floor_b), self._red)
        self.dirty = True
        return float(self._red.copy_to_host()[0])

    def largest_half_step_move(self, state) -> int:
        self.to_host(state)
        s, w = state, self.w
        x0, y0, z0 = (w[k].copy_to_host()[:s.n] for k in ("x0", "y0", "z0"))
        own = (s.kind == K.FLUID) & (s.halo == 0)
        disp = np.where(own, (s.x - x0) ** 2 + (s.y - y0) ** 2 + (s.z - z0) ** 2, 0.0)
        return int(np.argmax(disp))

    def corrector(self, state, dt: float) -> None:
        if self.n:
            _k_corrector[_blocks(self.n), TPB](self.ftype(dt), *self._integration_args(),
                                               self.ftype(self.rho_floor_b))
        self.dirty = True

    # ------------------------------------------------------------------ checks and sums
    def outside_box(self, state, lo, hi):
        if self.n == 0:
            return None
        d = self.d
        flag = cuda.device_array(self.n, np.int8)
        self._ired.copy_to_device(np.zeros(2, np.int32))
        _k_outside[_blocks(self.n), TPB](d["x"], d["y"], d["z"], d["kind"], d["halo"],
                                         *(float(v) for v in lo), *(float(v) for v in hi), flag,
                                         self._ired)
        if int(self._ired.copy_to_host()[0]) == 0:
            return None
        return flag.copy_to_host().astype(bool)

    def first_bad(self, state, vmax2, rho_lo, rho_hi) -> int:
        if self.n == 0:
            return -1
        d = self.d
        self._ired.copy_to_device(np.array([self.n, 0], np.int32))
        _k_first_bad[_blocks(self.n), TPB](d["x"], d["y"], d["z"], d["vx"], d["vy"], d["vz"],
                                           d["rho"], d["kind"], d["halo"], float(vmax2),
                                           float(rho_lo), float(rho_hi), self._ired)
        i = int(self._ired.copy_to_host()[0])
        return -1 if i >= self.n else i

    def fluid_sums(self, state):
        self._red.copy_to_device(np.zeros(8))
        if self.n:
            d = self.d
            _k_fluid_sums[_blocks(self.n, TPB * RED_CH), TPB](d["vx"], d["vy"], d["vz"], d["mass"], d["kind"],
                                                d["halo"], self._red)
        r = self._red.copy_to_host()
        return float(r[0]), float(r[1]), float(r[2]), int(round(r[3]))

    # ------------------------------------------------------------------ MPI rows
    def pack_rows(self, state, idx, fields) -> np.ndarray:
        """The rows of :func:`solvers.sph.state.pack_rows` gathered on the device: only
        ``len(idx) x len(fields)`` values cross to the host."""
        m = int(np.size(idx))
        out = np.empty((m, len(fields)), np.float64)
        if m == 0:
            return out
        d_idx = cuda.to_device(np.ascontiguousarray(idx, np.int64))
        d_out = cuda.device_array((m, len(fields)), np.float64)
        for j, k in enumerate(fields):
            if PRIMARY[k] is np.float64:
                _k_take_col[_blocks(m), TPB](self.d[k], d_idx, d_out, j)
        out[:] = d_out.copy_to_host()
        for j, k in enumerate(fields):
            if PRIMARY[k] is not np.float64:
                col = cuda.device_array(m, self.d[k].dtype)
                _k_take[_blocks(m), TPB](self.d[k], d_idx, col)
                v = col.copy_to_host()
                out[:, j] = v.astype(np.int64).view(np.float64) if k == "pid" else v
        return out

    def rows_in_bands(self, state, bands) -> np.ndarray:
        """Flagged on the device, compacted there (a scan): only the indices cross to the host."""
        n = self.n
        if n == 0:
            return np.zeros(0, np.int64)
        flag = cuda.device_array(n, np.int32)
        _k_in_bands[_blocks(n), TPB](self.d["x"], self.d["y"], self.d["halo"],
                                     cuda.to_device(np.ascontiguousarray(bands, np.float64)), flag)
        self._inclusive_scan(flag, n)
        m = int(flag[n - 1:n].copy_to_host()[0])
        if m == 0:
            return np.zeros(0, np.int64)
        out = cuda.device_array(m, np.int64)
        _k_compact[_blocks(n), TPB](flag, out)
        return out.copy_to_host()

    def unpack_rows(self, state, idx, fields, rows) -> None:
        m = int(np.size(idx))
        if m == 0:
            return
        d_idx = cuda.to_device(np.ascontiguousarray(idx, np.int64))
        d_rows = cuda.to_device(np.ascontiguousarray(rows, np.float64))
        for j, k in enumerate(fields):
            if PRIMARY[k] is np.float64:
                _k_put_col[_blocks(m), TPB](self.d[k], d_idx, d_rows, j)
            else:
                vals = unpack_rows(np.ascontiguousarray(rows[:, j:j + 1]), (k,))[k]
                _k_put[_blocks(m), TPB](self.d[k], d_idx, cuda.to_device(vals))
        self.dirty = True

    def pressure(self, state) -> np.ndarray:
        self.to_host(state)
        return K.tait_pressure(state.rho, self.rho0, self.b_coef, self.gamma)


# ---------------------------------------------------------------------------------- PTX check
def kernel_signatures(precision: str = "double") -> dict:
    """Argument types of every kernel as the backend launches them, for compiling without a device
    (:func:`compile_all`); must follow the launches in :class:`CUDABackend`."""
    ft = PRECISIONS[precision]
    F, I4, I1, I8, U1 = (np.zeros(2, t) for t in (ft, np.int32, np.int8, np.int64, np.uint8))
    F8 = np.zeros(2)
    W = np.zeros((2, 3), ft)
    consts = P.rate_constants(0.01, 3, 20.0, 1000.0, (0.0, 0.0, -9.81), 1e-6, 0.0, 0.02, 2, 0.1,
                              7.0, dbc=True)
    C = consts if precision == "double" else type(consts)(*(ft(v) for v in consts))
    f, r = ft(1.0), 1.0
    cells = (1, 1, 1)
    state = (F,) * 8 + (I1, I8, I1)
    integ = (F,) * 7 + (I1, I1) + (F,) * 14
    return {
        "_k_zero3": (I4, I4, I4),
        "_k_gather_state": (I4,) + state + state,
        "_k_copy": (F, F),
        "_k_copy_to": (F, F, 1),
        "_k_take_col": (F, I8, np.zeros((2, 2)), 1),
        "_k_put_col": (F, I8, np.zeros((2, 2)), 1),
        "_k_take": (I8, I8, I8),
        "_k_put": (I8, I8, I8),
        "_k_in_bands": (F, F, I1, np.zeros((2, 10)), I4),
        "_k_compact": (I4, I8),
        "_k_cell_count": (F, F, F, r, r, r, r) + cells + (I1, I4, I4, I4),
        "_k_cell_index": (F, F, F, r, r, r, r) + cells + (I4,),
        "_k_scan_chunks": (I4, 1, I4),
        "_k_add_chunk_offsets": (I4, 1, I4),
        "_k_fill_cells": (I4, I4, I4, I4),
        "_k_per_cell": (I4, I4, I4) + cells + (2, U1),
        "_k_tait_pr2": (F, C.inv_rho0, C.b_coef, C.gamma, F),
        "_k_rates": (F,) * 9 + (I1, I1, I8, I4, W, I4, I4, I4, U1) + cells + (2, C) + (F,) * 7,
        "_k_adami": (F,) * 5 + (I1, I1, I4, I4, U1) + cells + (r, r, r, r, 2, C, f, I4),
        "_k_mdbc": (F,) * 5 + (I1, I1, I8, I4, W, I4, I4, U1) + cells
                   + (r, r, r, r, 2, C, True, 0, f, I4),
        "_k_predictor": (f,) + integ + (f, F8),
        "_k_corrector": (f,) + integ + (f,),
        "_k_bounds": (F, F, F, F8),
        "_k_step_limits": (F,) * 7 + (I1, I1, F8),
        "_k_fluid_sums": (F,) * 4 + (I1, I1, F8),
        "_k_first_bad": (F,) * 7 + (I1, I1, r, r, r, I4),
        "_k_outside": (F, F, F, I1, I1, r, r, r, r, r, r, I1, I4),
    }


def compile_all(cc=(9, 0), precisions=("double", "single")) -> dict:
    """Compile every kernel to PTX for compute capability ``cc`` without a GPU (NVVM from the
    ``gpu`` extra): the typing and lowering a device would do at the first launch. Returns
    ``{(precision, kernel): PTX characters}``; raises on the first kernel that does not compile."""
    if numba.config.ENABLE_CUDASIM or cuda is None:
        raise RuntimeError("compile_all needs numba-cuda with NUMBA_ENABLE_CUDASIM=0")
    out = {}
    for precision in precisions:
        for name, args in kernel_signatures(precision).items():
            kernel = globals()[name]
            sig = tuple(numba.typeof(a) for a in args)
            ptx, _ = cuda.compile_ptx(kernel.py_func, sig, cc=cc)
            out[(precision, name)] = len(ptx)
    return out


if __name__ == "__main__":  # python -m solvers.sph.backends.cuda [major.minor]: the PTX check
    import sys
    import time

    arg = sys.argv[1] if len(sys.argv) > 1 else "9.0"
    try:
        cc = tuple(int(v) for v in arg.split("."))
        if len(cc) != 2:
            raise ValueError(arg)
    except ValueError:
        raise SystemExit(f"compute capability {arg!r}: give MAJOR.MINOR, e.g. 9.0 (H100, H200) or "
                         "8.0 (A100)") from None
    t0 = time.perf_counter()
    sizes = compile_all(cc)
    for (precision, name), n in sizes.items():
        print(f"{precision:6s} {name:22s} {n:8d} characters of PTX")
    print(f"compiled {len(sizes)} kernels for sm_{cc[0]}{cc[1]} in {time.perf_counter() - t0:.1f} s")
