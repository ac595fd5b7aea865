"""Distributed-memory domain for the SPH solver: a 2D (x-y) k-d tree over MPI ranks (issue 7).

:class:`KDTreeDomain` implements the hooks of :mod:`solvers.sph.domain` with mpi4py:

``attach(sim)``       every rank has read the whole particle file (or checkpoint); the tree is built
                      from the fluid particles (identically on every rank, no communication) and each
                      rank keeps the particles in its rectangle. A checkpoint from any rank count
                      therefore restarts on any other.
``migrate``           drops halo copies, sends own particles that left the rectangle to their new
                      owner (``Alltoallv``), then checks the fluid imbalance max/mean over ranks and
                      rebuilds the tree (:func:`solvers.sph.kdtree.build` with reductions, no
                      gathering of positions) when it exceeds ``rebalance_threshold`` (default 1.1),
                      migrating again; rebuilds are counted and logged. When a rebuild cannot get
                      below the threshold (fewer fluid particles than ranks), the next one waits
                      until the imbalance grows by the threshold factor again.
                      The load is the fluid-particle count (the study's rule); ``boundary_weight``
                      > 0 (``--boundary-weight``) adds that fraction of each own boundary
                      particle, for cases whose boundary particles are unevenly spread.
``exchange_halos``    ``refresh=False``: own particles (fluid and boundary) within
                      ``R = 2h + skin`` (x-y distance) of a neighbour's rectangle are sent with x, y,
                      z, vx, vy, vz, rho, mass, kind and pid and appended with ``halo = 1``.
                      Own particles lie in the rectangle at t^n and move less than skin/2 in the
                      half step (the solver checks it), so every pair closer than 2h at the
                      predicted positions is present. ``refresh=True`` sends x..rho again and
                      writes them into the same halo particles, found through the solver's sort
                      permutation (checked by particle id, with a search by id as the fallback).
``allreduce``         ``MPI.Allreduce`` of a small float64 array (sum / max / min).
``gather``            root gathers arrays (``Gatherv``) for frames and checkpoints.

Output choice: rank 0 gathers each frame and checkpoint and writes one file, the same files as a
serial run (downstream scripts read ``frames/frame_NNNNNN.nc`` directly, and one checkpoint keyed by
particle id restarts on any rank count). Memory on rank 0 while writing: a frame holds 8 float64
fields + the id per fluid particle (72 B), 0.27 GB for the study's 3.7 million fluid particles; a
checkpoint every particle (74 B), 0.44 GB for its 5.9 million -- the order of what reading the
particle file costs every rank at the start anyway. Per-rank parts would be the next step beyond
some 50 million particles.

Failure: a sanity-check failure is made collective by the solver (every rank raises the message of
the first rank that found a bad particle, so run.log on rank 0 names it); any other exception on
one rank ends the process with a non-zero exit, which ``python -m mpi4py`` turns into
``MPI_Abort`` of the whole job -- no rank waits in a collective for a rank that is gone.
"""

from __future__ import annotations

import logging
import time

import numpy as np

from . import kdtree
from .kernels import BOUNDARY, FLUID
from .state import PRIMARY, pack_rows, unpack_rows

log = logging.getLogger("solvers.sph")

HALO_FIELDS = ("x", "y", "z", "vx", "vy", "vz", "rho", "mass", "kind", "pid")
REFRESH_FIELDS = ("x", "y", "z", "vx", "vy", "vz", "rho")
MOVE_FIELDS = tuple(k for k in PRIMARY if k != "halo")
_OPS = ("sum", "max", "min")


class _HostRows:
    """The state's rows read, written, kept and appended on its host arrays (the CPU backend's
    arrays; a device backend's methods of the same names do it where its state lives)."""

    @staticmethod
    def pack_rows(state, idx, fields) -> np.ndarray:
        return pack_rows(state, idx, fields)

    @staticmethod
    def unpack_rows(state, idx, fields, rows) -> None:
        for k, col in unpack_rows(rows, fields).items():
            getattr(state, k)[idx] = col

    @staticmethod
    def fetch(state, fields) -> None:
        return None

    @staticmethod
    def keep(state, mask) -> None:
        state.keep(mask)

    @staticmethod
    def append(state, new: dict) -> None:
        state.append(new)


# what migration and the halo search read on the host (a device backend downloads only these)
DECISION_FIELDS = ("x", "y", "kind", "halo")


def _pids(rows, state, idx) -> np.ndarray:
    return rows.pack_rows(state, idx, ("pid",))[:, 0].view(np.int64)


class KDTreeDomain:
    """k-d tree decomposition over ``comm`` (default ``MPI.COMM_WORLD``)."""

    def __init__(self, comm=None, rebalance_threshold: float = 1.1, boundary_weight: float = 0.0):
        from mpi4py import MPI

        self.MPI = MPI
        self.comm = comm if comm is not None else MPI.COMM_WORLD
        self.rank = self.comm.Get_rank()
        self.size = self.comm.Get_size()
        if not rebalance_threshold > 1.0:
            raise ValueError(f"--rebalance-threshold {rebalance_threshold}: must be above 1 "
                             "(max/mean fluid count)")
        self.rebalance_threshold = float(rebalance_threshold)
        if not 0.0 <= boundary_weight <= 1.0:
            raise ValueError(f"--boundary-weight {boundary_weight}: must be in [0, 1]")
        # load of a rank = own fluid particles + boundary_weight x own boundary particles; 0 is the
        # study's rule (balance fluid particles), > 0 also spreads the boundary work
        self.boundary_weight = float(boundary_weight)
        self.tree: kdtree.KDTree | None = None
        self.sim = None
        self.radius = None
        self.rebuilds = 0
        self.comm_seconds = 0.0       # wall time inside MPI calls of the hooks
        self.halo_sent = 0            # halo particles sent at the last exchange
        self.imbalance = 1.0
        self._trigger = self.rebalance_threshold
        self._send_idx = np.zeros(0, np.int64)
        self._send_pid = np.zeros(0, np.int64)
        self._send_counts = np.zeros(self.size, np.int64)
        self._recv_counts = np.zeros(self.size, np.int64)
        self._halo_start = 0

    @property
    def is_root(self) -> bool:
        return self.rank == 0

    # ------------------------------------------------------------------ collectives
    def allreduce(self, values, op: str = "sum") -> np.ndarray:
        if op not in _OPS:
            raise ValueError(f"allreduce op {op!r}")
        a = np.ascontiguousarray(values, dtype=np.float64).ravel()
        out = np.empty_like(a)
        t0 = time.perf_counter()
        self.comm.Allreduce(a, out, op={"sum": self.MPI.SUM, "max": self.MPI.MAX,
                                        "min": self.MPI.MIN}[op])
        self.comm_seconds += time.perf_counter() - t0
        return out.reshape(np.shape(values))

    def _alltoallv(self, rows: np.ndarray, counts: np.ndarray, ncol: int) -> tuple:
        """Exchange rows (grouped by destination rank, ``counts`` per rank); returns rows received
        (grouped by source rank) and the received counts."""
        t0 = time.perf_counter()
        counts = np.ascontiguousarray(counts, np.int64)
        rcounts = np.empty(self.size, np.int64)
        self.comm.Alltoall(counts, rcounts)
        sc = (counts * ncol).astype(np.int64)
        rc = (rcounts * ncol).astype(np.int64)
        sd = np.concatenate([[0], np.cumsum(sc)[:-1]]).astype(np.int64)
        rd = np.concatenate([[0], np.cumsum(rc)[:-1]]).astype(np.int64)
        recv = np.empty((int(rcounts.sum()), ncol), np.float64)
        send = np.ascontiguousarray(rows, np.float64)
        self.comm.Alltoallv([send, (sc, sd), self.MPI.DOUBLE], [recv, (rc, rd), self.MPI.DOUBLE])
        self.comm_seconds += time.perf_counter() - t0
        return recv, rcounts

    def gather(self, arrays: dict) -> dict | None:
        """Concatenation over ranks (rank order) of each 1-D array, on the root; None elsewhere."""
        t0 = time.perf_counter()
        n = next(iter(arrays.values())).shape[0] if arrays else 0
        counts = np.array(self.comm.allgather(int(n)), np.int64)
        out = {} if self.is_root else None
        for k, a in arrays.items():
            a = np.ascontiguousarray(a)
            if self.is_root:
                buf = np.empty(int(counts.sum()), a.dtype)
                self.comm.Gatherv(a, [buf, counts], root=0)
                out[k] = buf
            else:
                self.comm.Gatherv(a, None, root=0)
        self.comm_seconds += time.perf_counter() - t0
        return out

    def broadcast(self, obj):
        """Rank 0's ``obj`` on every rank (collective)."""
        return self.comm.bcast(obj, root=0)

    def barrier(self) -> None:
        self.comm.Barrier()

    def first_message(self, msg: str | None) -> str | None:
        """The message of the lowest rank that has one, prefixed with that rank (collective)."""
        msgs = self.comm.allgather(msg)
        for r, m in enumerate(msgs):
            if m is not None:
                return f"rank {r}: {m}"
        return None

    # ------------------------------------------------------------------ checkpoints
    def checkpoint_dict(self) -> dict:
        """The decomposition at a checkpoint (collective): the tree, each rank's count of own
        particles (the checkpoint's particles are gathered in rank order), and the rebuild state,
        so that a restart on the same number of ranks continues with the same particles on the
        same ranks in the same order, bit-identically."""
        t0 = time.perf_counter()
        own = int(np.count_nonzero(self.sim.state.halo == 0))
        counts = np.array(self.comm.allgather(own), np.int64)
        self.comm_seconds += time.perf_counter() - t0
        t = self.tree
        return {"domain_nranks": np.int64(self.size), "domain_rank_counts": counts,
                "domain_axis": t.axis, "domain_split": t.split, "domain_left": t.left,
                "domain_right": t.right, "domain_boxes": t.boxes,
                "domain_trigger": np.float64(self._trigger),
                "domain_rebuilds": np.int64(self.rebuilds)}

    def restore(self, d: dict) -> bool:
        """Use a checkpoint's decomposition at :meth:`attach` when it was made on as many ranks as
        this run has (True); otherwise (another rank count, or an older checkpoint) the tree is
        built anew from the particles (False)."""
        self._restored = None
        if "domain_nranks" in d and int(d["domain_nranks"]) == self.size:
            self._restored = d
        return self._restored is not None

    # ------------------------------------------------------------------ set-up
    def attach(self, sim) -> None:
        """Partition the replicated initial state: build the tree, keep own particles (or, after
        :meth:`restore`, take the checkpoint's tree and this rank's own particles back)."""
        self.sim = sim
        if getattr(self, "_restored", None) is not None:
            self._attach_restored(sim)
            return
        # 2h + skin, + the reach of the ghost points (mdbc) and wall points (loads) beyond their
        # boundary particle
        self.radius = sim.cell_size * sim.params.reach + sim.halo_extra
        s = sim.state
        n = self.allreduce([s.n, -s.n], "max")
        if int(n[0]) != -int(n[1]):
            raise ValueError(f"rank {self.rank}: the ranks hold different particle sets ({s.n} here)"
                             " at start -- every rank must read the same particle file/checkpoint")
        if np.any(s.halo != 0):
            raise ValueError(f"{sim.source}: the initial state holds halo particles")
        f, w = self._weights(s)
        self.tree = kdtree.build(s.x[f], s.y[f], self.size, weights=w)
        s.keep(self.tree.owner(s.x, s.y) == self.rank)
        self._log_balance("initial decomposition")
        self._set_trigger()

    def _attach_restored(self, sim) -> None:
        d = self._restored
        self._restored = None
        self.radius = sim.cell_size * sim.params.reach + sim.halo_extra
        s = sim.state
        counts = np.asarray(d["domain_rank_counts"], np.int64)
        if int(counts.sum()) != s.n:
            raise ValueError(f"{sim.source}: the checkpoint's rank counts ({int(counts.sum())} "
                             f"particles) do not match its {s.n} particles -- fix: restart from "
                             "another checkpoint")
        self.tree = kdtree.KDTree(axis=np.asarray(d["domain_axis"]),
                                  split=np.asarray(d["domain_split"]),
                                  left=np.asarray(d["domain_left"]),
                                  right=np.asarray(d["domain_right"]),
                                  boxes=np.asarray(d["domain_boxes"]), nranks=self.size)
        start = int(counts[:self.rank].sum())
        mine = np.zeros(s.n, bool)
        mine[start:start + int(counts[self.rank])] = True
        s.keep(mine)
        self._trigger = float(d["domain_trigger"])
        self.rebuilds = int(d["domain_rebuilds"])
        self._log_balance("decomposition of the checkpoint")

    def _weights(self, s):
        """(selection, weights) of the particles the tree balances; weights None = count."""
        if self.boundary_weight == 0.0:
            return s.kind == 0, None
        own = s.halo == 0
        return own, np.where(s.kind[own] == 0, 1.0, self.boundary_weight)

    def _fluid_counts(self) -> np.ndarray:
        """Load per rank: own fluid particles (+ boundary_weight x own boundary particles)."""
        s = self.sim.state
        own = s.halo == 0
        nf = float(np.count_nonzero(own & (s.kind == 0)))
        if self.boundary_weight > 0:
            nf += self.boundary_weight * float(np.count_nonzero(own & (s.kind != 0)))
        t0 = time.perf_counter()
        c = np.array(self.comm.allgather(nf), np.float64)
        self.comm_seconds += time.perf_counter() - t0
        return c

    def _log_balance(self, what: str) -> None:
        c = self._fluid_counts()
        self.imbalance = float(c.max() / c.mean()) if c.mean() > 0 else 1.0
        if self.is_root:
            log.info("%s on %d ranks: load (fluid + %g x boundary particles) per rank %.0f..%.0f, "
                     "imbalance max/mean %.4f", what, self.size, self.boundary_weight, c.min(),
                     c.max(), self.imbalance)

    # ------------------------------------------------------------------ hooks
    def migrate(self, state, rows=None) -> None:
        """``rows``: the backend (its ``fetch`` / ``keep`` / ``append`` / ``pack_rows`` act where
        the state lives; host arrays when None)."""
        rows = rows or _HostRows
        rows.fetch(state, DECISION_FIELDS)
        if np.any(state.halo != 0):
            rows.keep(state, state.halo == 0)
        self._move(state, rows=rows)
        c = self._fluid_counts()
        self.imbalance = float(c.max() / c.mean()) if c.mean() > 0 else 1.0
        if self.imbalance <= self.rebalance_threshold:
            self._trigger = self.rebalance_threshold  # balanced again: the plain rule holds
        if self.imbalance > self._trigger:
            before = self.imbalance
            f, w = self._weights(state)
            self.tree = kdtree.build(state.x[f], state.y[f], self.size,
                                     reduce_sum=lambda v: self.allreduce(v, "sum"),
                                     reduce_max=lambda v: self.allreduce(v, "max"), weights=w)
            self._move(state, everything=True, rows=rows)
            self.rebuilds += 1
            c = self._fluid_counts()
            self.imbalance = float(c.max() / c.mean()) if c.mean() > 0 else 1.0
            trigger = self._trigger
            self._set_trigger()
            if self.is_root:
                log.info("step %d: fluid imbalance %.4f > %.4g: k-d tree rebuilt (rebuild %d), "
                         "imbalance now %.4f", self.sim.step_count if self.sim else -1, before,
                         trigger, self.rebuilds, self.imbalance)
                if self._trigger > self.rebalance_threshold:
                    log.warning("the k-d tree cannot balance below the threshold %.4g (imbalance "
                                "%.4f: too few fluid particles per rank, or whole lattice planes); "
                                "next rebuild when the imbalance exceeds %.4f",
                                self.rebalance_threshold, self.imbalance, self._trigger)

    def _set_trigger(self) -> None:
        """Imbalance that triggers the next rebuild: the threshold, or -- when the last rebuild
        could not get below it (fewer fluid particles than ranks, lattice planes kept whole) --
        the imbalance it reached times the threshold, so the tree is not rebuilt every step."""
        t = self.rebalance_threshold
        self._trigger = t if self.imbalance <= t else self.imbalance * t

    def _move(self, state, everything: bool = False, rows=_HostRows) -> None:
        """Send own particles outside this rank's rectangle to their owners.

        Boundary particles never move, so between rebuilds of the tree only the fluid particles
        are tested (``everything=True`` after a rebuild tests all)."""
        if everything:
            cand = np.arange(state.n)
        else:
            cand = np.flatnonzero(state.kind != BOUNDARY)  # fluid and open-boundary buffers
        owner = self.tree.owner(state.x[cand], state.y[cand])
        leaving = owner != self.rank
        idx, dest = cand[leaving], owner[leaving]
        order = np.argsort(dest, kind="stable")
        idx, dest = idx[order], dest[order]
        go = np.zeros(state.n, bool)
        go[idx] = True
        counts = np.bincount(dest, minlength=self.size).astype(np.int64)
        packed = rows.pack_rows(state, idx, MOVE_FIELDS)
        recv, _ = self._alltoallv(packed, counts, len(MOVE_FIELDS))
        if idx.size:
            rows.keep(state, ~go)
        if recv.shape[0]:
            new = unpack_rows(recv, MOVE_FIELDS)
            new["halo"] = np.zeros(recv.shape[0], np.int8)
            rows.append(state, new)

    def exchange_halos(self, state, refresh: bool, order: np.ndarray | None = None,
                       rows=None) -> None:
        if not refresh:
            self._send_halos(state, rows or _HostRows)
        else:
            self._refresh_halos(state, order, rows or _HostRows)

    def _send_halos(self, state, rows=_HostRows) -> None:
        rows.fetch(state, DECISION_FIELDS)
        own = np.flatnonzero(state.halo == 0)
        r2 = self.radius * self.radius
        idx_list, counts = [], np.zeros(self.size, np.int64)
        x, y = state.x[own], state.y[own]
        for r in self.tree.neighbours(self.rank, self.radius):
            sel = own[self.tree.distance2(x, y, r) <= r2]
            idx_list.append(sel)
            counts[r] = sel.size
        idx = np.concatenate(idx_list) if idx_list else np.zeros(0, np.int64)
        packed = rows.pack_rows(state, idx, HALO_FIELDS)
        recv, rcounts = self._alltoallv(packed, counts, len(HALO_FIELDS))
        self._send_idx = idx
        self._send_pid = packed[:, HALO_FIELDS.index("pid")].view(np.int64).copy()
        self._send_counts, self._recv_counts = counts, rcounts
        self.halo_sent = int(idx.size)
        self._halo_start = state.n
        nh = recv.shape[0]
        new = unpack_rows(recv, HALO_FIELDS)
        new["halo"] = np.ones(nh, np.int8)
        rows.append(state, new)
        self._halo_slots = np.arange(self._halo_start, state.n)
        self._halo_pid = new["pid"]

    @staticmethod
    def _inverse_sort(state, perm) -> np.ndarray | None:
        """Position after the solver's sort (``perm``: new[i] = old[perm[i]]) of the particle held
        at each index before it; None when there is no usable permutation."""
        if perm is None or perm.shape[0] != state.n:
            return None
        inv = np.empty(state.n, np.int64)
        inv[perm] = np.arange(state.n)
        return inv

    def _current(self, state, old_idx: np.ndarray, pids: np.ndarray, inv, rows) -> np.ndarray:
        """Where the particles held at ``old_idx`` before the solver's sort are now."""
        if inv is not None:
            new = inv[old_idx]
            if np.array_equal(_pids(rows, state, new), pids):
                return new
        allpid = _pids(rows, state, np.arange(state.n))  # fallback: search by particle id
        order = np.argsort(allpid, kind="stable")
        pos = np.searchsorted(allpid[order], pids)
        return order[pos]

    def _refresh_halos(self, state, order, rows) -> None:
        """The halo copies updated to their owners' current state; ``rows`` reads and writes the
        particles' fields (:class:`_HostRows`, or a device backend's ``pack_rows`` /
        ``unpack_rows``, which move only the halo rows between device and host)."""
        inv = self._inverse_sort(state, order)
        send_now = self._current(state, self._send_idx, self._send_pid, inv, rows)
        packed = rows.pack_rows(state, send_now, REFRESH_FIELDS)
        recv, _ = self._alltoallv(packed, self._send_counts, len(REFRESH_FIELDS))
        # the halos were appended in receive order at _halo_slots; the sort moved them
        slots = self._current(state, self._halo_slots, self._halo_pid, inv, rows)
        rows.unpack_rows(state, slots, REFRESH_FIELDS, recv)

    def summary(self) -> dict:
        return {"ranks": self.size, "decomposition": "k-d tree in x-y",
                "rebalance_threshold": self.rebalance_threshold, "rebuilds": self.rebuilds,
                "boundary_weight": self.boundary_weight,
                "imbalance_last": self.imbalance, "comm_seconds_rank0": self.comm_seconds,
                "boxes": self.tree.boxes.tolist() if self.tree is not None else None}
