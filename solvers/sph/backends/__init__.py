"""Backends of the SPH solver: where the particle arrays live and which code runs the step's kernels.

:class:`~solvers.sph.solver.Simulation` holds the method (the order of a step, the time-step rule,
the checks and their messages, the MPI hooks); a backend holds the arrays the kernels work on and runs
them. Every backend implements :class:`~solvers.sph.backends.base.Backend`; ``--backend`` /
``sph.backend`` chooses one by name:

``cpu``   the numba kernels on the host's cores (:mod:`solvers.sph.backends.cpu`), threads per rank

A device backend (CUDA, the GPU issue) keeps the particle state on the device between steps and
copies to the host only where :meth:`Backend.to_host` is called: frames, checkpoints, probes, loads and
the MPI halo exchange.
"""

from __future__ import annotations

from .base import Backend
from .cpu import CPUBackend

BACKENDS = {"cpu": CPUBackend}


def make_backend(name: str, **settings) -> Backend:
    """The backend called ``name`` (a key of :data:`BACKENDS`), built with the solver's settings."""
    try:
        cls = BACKENDS[name]
    except KeyError:
        raise ValueError(f"SPH backend {name!r} is not known: choose one of {list(BACKENDS)}") from None
    return cls(**settings)


__all__ = ["BACKENDS", "Backend", "CPUBackend", "make_backend"]
