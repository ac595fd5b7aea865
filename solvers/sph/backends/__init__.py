"""Backends of the SPH solver: where the particle arrays live and which code runs the step's kernels.

:class:`~solvers.sph.solver.Simulation` holds the method (the order of a step, the time-step rule,
the checks and their messages, the MPI hooks); a backend holds the arrays the kernels work on and runs
them. Every backend implements :class:`~solvers.sph.backends.base.Backend`; ``--backend`` /
``sph.backend`` chooses one by name:

``cpu``   the numba kernels on the host's cores (:mod:`solvers.sph.backends.cpu`), threads per rank
``cuda``  numba-cuda kernels on one GPU per rank (:mod:`solvers.sph.backends.cuda`); the particle
          state stays on the device between steps and is copied to the host only where
          :meth:`Backend.to_host` is called: frames, checkpoints, probes, loads, MPI halos

Both compose the same formulas (:mod:`solvers.sph.physics`, the per-particle wall treatments of
:mod:`solvers.sph.boundaries`). ``--precision`` / ``sph.precision``: ``double`` (both) or ``single``
(cuda).
"""

from __future__ import annotations

import importlib

from .base import Backend
from .cpu import CPUBackend

# name -> class, or "module:Class" in this package, imported when chosen (numba-cuda costs ~1 s to
# import and is an optional extra)
BACKENDS = {"cpu": CPUBackend, "cuda": "cuda:CUDABackend"}
PRECISIONS = ("double", "single")


def backend_class(name: str):
    """The class of the backend called ``name`` (a key of :data:`BACKENDS`)."""
    try:
        cls = BACKENDS[name]
    except KeyError:
        raise ValueError(f"SPH backend {name!r} is not known: choose one of {list(BACKENDS)}") from None
    if isinstance(cls, str):
        module, attr = cls.split(":")
        cls = getattr(importlib.import_module(f"{__name__}.{module}"), attr)
    return cls


def make_backend(name: str, **settings) -> Backend:
    """The backend called ``name`` (a key of :data:`BACKENDS`), built with the solver's settings."""
    return backend_class(name)(**settings)


__all__ = ["BACKENDS", "PRECISIONS", "Backend", "CPUBackend", "backend_class", "make_backend"]
