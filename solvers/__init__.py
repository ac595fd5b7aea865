"""Numba solvers: SPH tsunami (``solvers.sph``) and OCM seismic response (``solvers.ocm``).

Solvers know nothing of Snakemake, GIS or the CCD: they read and write their own documented files.
"""
