# Local runs: `snakemake --profile profiles/default` (the same as the plain
# `snakemake --cores all` the Makefile uses, written down).
cores: all                  # every core of this machine
resources:
  - gpu=1                   # at most one job holding the (single) GPU at a time; jobs fall back to the CPU without one
keep-going: false
rerun-incomplete: true      # a job killed half-way is rerun, its outputs removed first
printshellcmds: false
show-failed-logs: true      # print the log of a failed job (each rule writes one)
# Per-rule overrides, if a machine needs them (names are rules; values as in
# config `resources:`):
# set-threads:
#   train: 8
# set-resources:
#   train:
#     mem_mb: 16000
