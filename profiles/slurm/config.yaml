# SLURM: `snakemake --profile profiles/slurm --configfile config/kitti.yaml`
# Needs `pip install snakemake-executor-plugin-slurm` (Snakemake 9's own SLURM
# executor). Snakemake stays on the login node and submits one sbatch job per
# rule job; the prepared stores, ORB caches and models must be on a shared file
# system. Edit the partition and account names for your cluster.
executor: slurm
jobs: 100                   # jobs queued or running at once
latency-wait: 60            # seconds to wait for outputs to appear on the shared file system
rerun-incomplete: true
show-failed-logs: true
retries: 1                  # a preempted or failed job is submitted once more
default-resources:
  slurm_partition: cpu      # where CPU-only rules go
  slurm_account: my_account
  runtime: 30               # minutes; rules declare their own (config `resources:`)
  mem_mb: 2000
# GPU rules (train, adapt, infer, plot_attention's model is small and stays on CPU):
# the rules declare gpu=1, which the slurm executor turns into --gpus=1; put them on
# the GPU partition. Threads become --cpus-per-task.
set-resources:
  train:
    slurm_partition: gpu
    gpu: 1
    # gpu_model: a100        # --gpus=a100:1, if the cluster names its GPUs
    runtime: 2880           # 200,000 iterations at ~0.5 s a step (see docs/SCALING.md)
    mem_mb: 32000
  adapt:
    slurm_partition: gpu
    gpu: 1
    runtime: 240
    mem_mb: 16000
  infer:
    slurm_partition: gpu
    gpu: 1
    runtime: 30
    mem_mb: 8000
set-threads:
  train: 8                  # DataLoader workers + the main process
  prepare_kitti_raw: 2
  orb: 2
