"""One Component Model (OCM) seismic response of many RC buildings, in numba.

Pipeline (each step its own module; nothing here knows of Snakemake, GIS or the CCD):

* :mod:`solvers.ocm.ground_motion` -- K-NET, PEER AT2 and two-column readers, PGA scaling, baseline
  correction.
* :mod:`solvers.ocm.design` -- arrow (iii) engineering: from footprint rectangle, height and storeys
  to a member-level OCM skeleton (column grid, beams, sections and reinforcement designed to the
  Japanese code: C0 = 0.2, Ai distribution, drift <= 1/200), with AIJ spring properties. Every
  formula and its source is in that module's docstring.
* :mod:`solvers.ocm.model_file` -- the documented model file (nodes, members, masses, springs).
* :mod:`solvers.ocm.frame` -- static analysis of planar OCM frames (members = elastic element +
  rotational end springs, shear flexibility, column axial springs, rigid diaphragm).
* :mod:`solvers.ocm.condense` -- **the reduction**: once per building, the members of each
  principal direction are condensed into one storey-level model (flexural storey spring from the
  static condensation of the lumped frame under the design load pattern, with the yield strength by
  the nodal moment distribution method and the yield stiffness from Sugano's alpha_y of every member;
  shear storey spring from the columns' shear springs, in series). Torsion and biaxial interaction
  are not represented (symmetric grid, rigid diaphragm).
* :mod:`solvers.ocm.takeda` -- Takeda hysteresis (trilinear primary, unloading k_y (d_y/d_m)^0.4,
  peak-oriented reloading, inner loops) for both storey springs.
* :mod:`solvers.ocm.kernel` -- Newmark average acceleration with Newton iterations and sub-stepping,
  Rayleigh / stiffness-proportional damping, P-Delta, one numba kernel over all buildings (prange).
* :mod:`solvers.ocm.storey`, :mod:`solvers.ocm.run`, :mod:`solvers.ocm.response` -- packing,
  MPI driver with cost-based balancing, response file.

Command line: ``python -m solvers.ocm run MODELS --motion EAST [NORTH] --out RESPONSE.nc``.
"""
