# Conda environment for the SLURM runner: `snakemake --profile profiles/slurm`
# on the login node. Apart from envs/orbsfm.yaml because the SLURM executor
# plugin 2.8.0 needs numpy>=2.4.5 and the pinned OpenCV numpy<2.3; the jobs'
# `orbsfm` commands come from the orbsfm environment (on PATH, or `--sdm conda`).
# Same pins as requirements-slurm.lock and pyproject's slurm-runner group.
channels:
  - conda-forge
  - nodefaults
dependencies:
  - python=3.11
  - pip
  - pip:
      - snakemake==9.27.1
      - snakemake-executor-plugin-slurm==2.8.0
      - snakemake-executor-plugin-slurm-jobstep==0.6.1
      - numpy==2.4.6
      - pandas==3.1.2
