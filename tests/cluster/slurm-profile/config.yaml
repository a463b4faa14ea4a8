# profiles/slurm for the one-node test cluster of tests/cluster/slurm_up.sh
# (tests/test_slurm.py): the same executor, retries and partitions, with what a
# laptop-sized cluster needs instead. Differences from profiles/slurm:
# - no account (the test cluster keeps none) and job states from squeue (no
#   accounting database; the cluster keeps finished jobs for 10 minutes);
# - status checks from 1 s after a submission, not 40;
# - the GPU rules still go to the `gpu` partition, but ask for no GPU (none here);
# - small memory and time requests, 2 jobs at once (2 CPUs).
executor: slurm
jobs: 2
latency-wait: 5
rerun-incomplete: true
show-failed-logs: true
retries: 1                  # a cancelled or preempted job is submitted once more
slurm-no-account: true
slurm-status-command: squeue
slurm-init-seconds-before-status-checks: 1
default-resources:
  slurm_partition: cpu
  runtime: 20
  mem_mb: 1500
set-resources:
  train:
    slurm_partition: gpu
    gpu: 0
    mem_mb: 4000
  adapt:
    slurm_partition: gpu
    gpu: 0
    mem_mb: 4000
  infer:
    slurm_partition: gpu
    gpu: 0
    mem_mb: 3000
