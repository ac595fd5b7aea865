# Merewether at the study's resolution: 1 m particles on the 1 m CCD grid and 50 s of tsunami
# (Table 3.1 / Sec. 3: 0.001 s x 50,000 steps). Use with the default config:
#   snakemake --cores all --configfile config/config.yaml config/scenarios/merewether_full.yaml
# About 8x the particles of the default and 10x the simulated time: a cluster job
# (profiles/slurm, mpi.sph_tasks ranks).
scenario: merewether_full
tsunami:
  particle_spacing: 1.0
sph:
  end_time: 50.0
  frame_interval: 1.0
# the cluster job sizes (the SLURM --ntasks of run_sph and run_sra under profiles/slurm)
mpi:
  sph_tasks: 64
  ocm_tasks: 24
