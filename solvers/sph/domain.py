"""Where the distributed-memory decomposition plugs in: the :class:`Domain` protocol.

:class:`~solvers.sph.solver.Simulation` calls these hooks at fixed points of every step; a serial run
uses :class:`SerialDomain`, whose hooks do nothing. The k-d tree decomposition
(:class:`~solvers.sph.mpi_domain.KDTreeDomain`) implements the same protocol:

``migrate(state, rows)``            after a step: hand own particles that left the subdomain to
                                    their new owner, drop halo copies, rebalance if needed;
                                    ``rows``: the backend, through which the particles are read
                                    (``fetch``, ``pack_rows``), kept and appended where they live
``exchange_halos(state, refresh, order)``
                                    before each rate evaluation: append (``refresh=False``, first
                                    evaluation of a step) or update in place (``refresh=True``, the
                                    predictor-corrector's second evaluation; same particles, same
                                    slots, found again through ``order``, the permutation of the
                                    solver's cell sort since the append) halo copies with
                                    ``halo == 1`` of the particles within 2h (+ skin) of this
                                    subdomain; ``rows``: the backend, whose ``pack_rows`` /
                                    ``unpack_rows`` read and write the refreshed rows where the
                                    state lives (a device backend moves only those rows)
``allreduce(values, op)``           global sum / max / min of a small float array
``gather(arrays)``                  arrays of every rank concatenated on the root (frames,
                                    checkpoints)
``attach(sim)``                     at construction: take the rank's share of the replicated
                                    initial state
``first_message(msg)``              the message of the lowest rank that has one (collective)
``broadcast(obj)``, ``barrier()``    rank 0's object on every rank; wait for every rank
``rank``, ``size``, ``is_root``     this process and the number of them

The solver sorts and searches neighbours over whatever particles a rank holds (own + halo), computes
rates only for own particles and integrates only those, so nothing else changes with MPI.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Domain(Protocol):
    rank: int
    size: int

    @property
    def is_root(self) -> bool: ...

    def attach(self, sim) -> None: ...

    def migrate(self, state, rows=None) -> None: ...

    def exchange_halos(self, state, refresh: bool, order: np.ndarray | None = None,
                       rows=None) -> None: ...

    def allreduce(self, values, op: str = "sum") -> np.ndarray: ...

    def first_message(self, msg: str | None) -> str | None: ...

    def gather(self, arrays: dict) -> dict | None: ...

    def broadcast(self, obj): ...

    def barrier(self) -> None: ...


class SerialDomain:
    """One process holds every particle: no halos, no migration, reductions are the identity."""

    rank = 0
    size = 1

    @property
    def is_root(self) -> bool:
        return True

    def attach(self, sim) -> None:
        return None

    def migrate(self, state, rows=None) -> None:
        return None

    def exchange_halos(self, state, refresh: bool, order=None, rows=None) -> None:
        return None

    def allreduce(self, values, op: str = "sum") -> np.ndarray:
        if op not in ("sum", "max", "min"):
            raise ValueError(f"allreduce op {op!r}")
        return np.asarray(values, dtype=np.float64)

    def first_message(self, msg):
        """The message of the lowest rank that has one (collective; here: ``msg``)."""
        return msg

    def gather(self, arrays: dict) -> dict:
        """Arrays of every rank concatenated on the root (here: the arrays themselves)."""
        return arrays

    def broadcast(self, obj):
        """Rank 0's ``obj`` on every rank (here: ``obj``)."""
        return obj

    def barrier(self) -> None:
        return None


def default_domain(rebalance_threshold: float = 1.1, boundary_weight: float = 0.0):
    """SerialDomain for one process; :class:`~solvers.sph.mpi_domain.KDTreeDomain` when the job is
    an MPI job of more than one rank (``mpiexec -n N python -m mpi4py -m solvers.sph ...``).
    ``rebalance_threshold``: load imbalance max/mean above which the k-d tree is rebuilt;
    ``boundary_weight``: a boundary particle's share of the load (0: fluid particles only)."""
    import sys

    if "mpi4py" in sys.modules or "mpi4py.MPI" in sys.modules:
        try:
            from mpi4py import MPI  # noqa: PLC0415

            size = MPI.COMM_WORLD.Get_size()
        except Exception:  # pragma: no cover - mpi4py present but unusable
            size = 1
        if size > 1:
            from .mpi_domain import KDTreeDomain  # noqa: PLC0415

            return KDTreeDomain(MPI.COMM_WORLD, rebalance_threshold=rebalance_threshold,
                                boundary_weight=boundary_weight)
    return SerialDomain()
