"""Weakly compressible SPH (Fujita et al., Section 2.1.1) in numba: ``python -m solvers.sph run ...``.

Modules: :mod:`~solvers.sph.particle_file` (the input contract), :mod:`~solvers.sph.kernels` (numba
loops), :mod:`~solvers.sph.solver` (the time stepper), :mod:`~solvers.sph.domain` (the MPI hooks),
:mod:`~solvers.sph.output` (frames, VTK, diagnostics, checkpoints), :mod:`~solvers.sph.runner` (the run
loop), :mod:`~solvers.sph.probes`, :mod:`~solvers.sph.cases` (validation geometries),
:mod:`~solvers.sph.__main__` (the command line).
"""

__version__ = "0.1.0"
