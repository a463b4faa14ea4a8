# profiles/slurm for the one-node test cluster of tests/cluster/slurm_up.sh
# (tests/test_slurm.py): the same executor, retries and partitions, with what a
# laptop-sized cluster needs instead. Differences from profiles/slurm:
# - no account (the test cluster keeps none) and job states from squeue (no
#   accounting database; the cluster keeps finished jobs for 10 minutes);
# - status checks from 1 s after a submission, not 40;
# - the GPU rules still go to the `gpu` partition, but ask for no GPU (none here);
# - small memory and time requests, 2 jobs at once (2 CPUs);
# - the tiny world's short jobs in group jobs: each SLURM job pays about 10 s to start
#   (its own Snakemake) and up to 20 s before the executor sees it end, where the
#   jobs themselves take 1-3 s. The rendering, preparation, ORB and the guess go in one
#   group job ("data"), inference and SOA in one ("predict"), evaluation and the table
#   in one ("report"); the trainings stay single jobs, one SLURM job a run.
executor: slurm
jobs: 2
cores: 2                    # also caps each group job (below) at the 2 CPUs of the node
latency-wait: 5
rerun-incomplete: true
show-failed-logs: true
retries: 1                  # a cancelled or preempted job is submitted once more
slurm-no-account: true
slurm-status-command: squeue
slurm-init-seconds-before-status-checks: 1
groups:
  - synth_kitti_raw_calib=data
  - synth_kitti_raw_drive=data
  - synth_kitti_odometry=data
  - synth_vkitti2=data
  - prepare_kitti_raw=data
  - prepare_kitti_odometry=data
  - prepare_vkitti2=data
  - kitti_raw_manifest=data
  - orb=data
  - constant_velocity=data
  - groundtruth=data
  - infer=predict
  - adapt=predict
  - evaluate=report
  - table=report
group-components:
  - data=1000
  - predict=1000
  - report=1000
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
