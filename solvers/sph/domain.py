"""Where the distributed-memory decomposition plugs in (issue 7).

:class:`~solvers.sph.solver.Simulation` calls these hooks at fixed points of every step; a serial run
uses :class:`SerialDomain`, whose hooks do nothing. A k-d tree decomposition implements the same
interface:

``migrate(state)``                  after a step: hand own particles that left the subdomain to
                                    their new owner, drop halo copies, rebalance if needed
``exchange_halos(state, refresh)``  before each rate evaluation: append (``refresh=False``, first
                                    evaluation of a step) or update in place (``refresh=True``, the
                                    predictor-corrector's second evaluation; same particles, same
                                    slots) halo copies with ``halo == 1`` of the particles within
                                    2h (+ skin) of this subdomain
``allreduce(values, op)``           global sum / max / min of a small float array
``gather_counts``                   (not needed serially)

The solver sorts and searches neighbours over whatever particles a rank holds (own + halo), computes
rates only for own particles and integrates only those, so nothing else changes with MPI.
"""

from __future__ import annotations

import numpy as np


class SerialDomain:
    """One process holds every particle: no halos, no migration, reductions are the identity."""

    rank = 0
    size = 1

    @property
    def is_root(self) -> bool:
        return True

    def migrate(self, state) -> None:
        return None

    def exchange_halos(self, state, refresh: bool) -> None:
        return None

    def allreduce(self, values, op: str = "sum") -> np.ndarray:
        if op not in ("sum", "max", "min"):
            raise ValueError(f"allreduce op {op!r}")
        return np.asarray(values, dtype=np.float64)


def default_domain():
    """SerialDomain, after making sure the job really is a single process.

    Run as ``mpiexec -n N python -m mpi4py -m solvers.sph ...`` with N > 1 before issue 7 lands, the
    solver refuses instead of running N identical copies.
    """
    import sys

    if "mpi4py" in sys.modules or "mpi4py.MPI" in sys.modules:
        try:
            from mpi4py import MPI  # noqa: PLC0415

            size = MPI.COMM_WORLD.Get_size()
        except Exception:  # pragma: no cover - mpi4py present but unusable
            size = 1
        if size > 1:
            raise ValueError(f"this build of solvers.sph runs on one MPI rank, the job has {size} "
                             "ranks -- fix: run with -n 1 (the domain decomposition is issue 7)")
    return SerialDomain()
