# Snakemake reads this profile by itself for every run from this folder
# (`profiles/default/` is its default), so it holds only what suits any machine.
cores: all                  # every core of this machine
rerun-incomplete: true      # a job killed half-way is rerun, its outputs removed first
show-failed-logs: true      # print the log of a failed job (each rule writes one)
# On a machine with GPUs, let at most that many GPU jobs (train, infer, adapt) run
# at once; without a limit they all share the device. Not set here: on a CPU-only
# machine it would make the CPU jobs wait for one another.
# resources:
#   - gpu=1
# Per-rule overrides (rule names; values as in the config's `resources:`):
# set-threads:
#   train: 8
# set-resources:
#   train:
#     mem_mb: 16000
