# The paper's settings on real downloads. Replace the three roots with your
# folders (see README, "Real KITTI"), then:
#   snakemake --cores all --configfile config/kitti.yaml
# Validated against workflow/schemas/config.schema.yaml: a root that does not
# exist stops the run before any job starts, naming the key and the path.

# No synthetic world (this replaces config.yaml's `synthetic` section when
# passed with --configfile).
synthetic: null

datasets:
  kitti_raw:
    # Unzipped KITTI-raw "synced+rectified" drives and the per-date calibration:
    #   {root}/2011_09_26/calib_cam_to_cam.txt ...
    #   {root}/2011_09_26/2011_09_26_drive_0001_sync/image_02/data/*.png
    root: /path/to/kitti_raw
    drives: auto
    cameras: ["02", "03"]
    test_scenes: config/splits/eigen_test_scenes.txt
    static_frames: null
    min_speed_mps: 1.0
    val_fraction: 0.1
    split_seed: 8964
    odometry_mapping: config/splits/odometry_to_raw.yaml
  kitti_odometry:
    # data_odometry_color.zip + data_odometry_calib.zip + data_odometry_poses.zip:
    #   {root}/sequences/00/image_2/000000.png, {root}/sequences/00/calib.txt,
    #   {root}/sequences/00/times.txt, {root}/poses/00.txt
    root: /path/to/kitti_odometry
    sequences: ["00", "01", "02", "03", "04", "05", "06", "07", "08", "09", "10"]
    camera: 2
  vkitti2:
    # vkitti_2.0.3_rgb.tar, vkitti_2.0.3_depth.tar, vkitti_2.0.3_textgt.tar:
    #   {root}/Scene01/clone/frames/rgb/Camera_0/rgb_00000.jpg, {root}/Scene01/clone/extrinsic.txt
    root: /path/to/vkitti2
    scenes: ["01", "20"]
    conditions: [clone, fog, morning]
    camera: 0

prepare:
  width: 832
  height: 256
  interpolation: area
  compression: none               # none | lz4 | zstd (frame chunks; none is fastest)

# Sparse ORB per prepared frame (paper section III-C). Every value goes into
# orb_id, the folder name under orb/: a new value makes a new cache beside the old.
orb:
  nfeatures: 1000
  scale_factor: 2.0
  nlevels: 8
  edge_threshold: 31
  first_level: 0
  wta_k: 2
  score_type: harris
  patch_size: 31
  fast_threshold: 20
  gray: bgr                       # the released code's: an RGB frame converted to gray as if it were BGR

# Training runs at the paper's settings (Adam 1e-4, batch 4, 200 epochs x 1000
# iterations, flip, 832x256, ResNet-50 DepthNet). `pretrained` may name a local
# torchvision ImageNet state dict (nothing is downloaded).
# Snakemake merges this file over config/config.yaml key by key, so every
# training option the synthetic default sets is set back to the paper's here
# (tests/test_config.py checks that none is left out).
# The loss, flip, DepthNet batches, squeeze conv and ORB tensor are the released
# code's (SG-VO @ 1502032, scripts/train.sh): what the paper's models were trained
# with. README, "Released behaviours", lists each and why orbsfm's own default
# differs; benchmarks/release_parity.py checks a whole step against the release.
training:
  defaults:
    depth_encoder: 50
    depth_width: 1.0
    pose_width: 1.0
    pose_scale: [0.01, 0.01]      # SC-SfMLearner's output factor
    pose_mirror: false
    pose_antisymmetric: false
    antisymmetric_ramp: [0, 0]
    loss_scales: 1                # SC-SfMLearner: single scale
    loss: &released_loss          # orbsfm.models.loss_options.RELEASED_LOSS
      images: normalised          # the loss compares the networks' (x - 0.45) / 0.225 frames
      ssim: true
      self_mask: true
      auto_mask: true             # train.sh: --with-auto-mask 1
      identity_clamp: false       # the unwarped error is not clamped to [0, 1]
      grid: half_pixel            # normalised for align_corners=True, sampled with False
      in_image: strict
      padding: border             # train.sh: --padding-mode border
      zeros_outside: exact
      smooth: depth               # smoothness on mean-normalised depth (1 / disp)
      min_mask_entries: 10000     # a mask of 10,000 entries or fewer counts as 0
      scale_mode: upsampled_depth
    flip_cx: w-cx                 # the released flip's principal point
    depth_batches: frame          # the DispNet on the targets, then on each reference batch
    pose_shared_squeeze: true     # one squeeze conv for both decoder inputs
    iterations: 200000
    batch_size: 4
    lr: 1.0e-4
    warmup: 0
    lr_schedule: constant
    best: val
    seed: 0
    flip: true
    weights: {photometric: 1.0, smoothness: 0.1, geometry: 0.5}
    densify: {flag_value: 0.00392156862745098, rounding: trunc, collisions: last}  # released: 1/255, int(), last wins
    val_every: 1000
    val_snippets: 512
    checkpoint_every: 1000
    num_workers: 4
    amp: false
    pretrained: null
  seeds: [0]                      # one training a run, as the paper (config.yaml trains 3 seeds of each)
  runs:
    baseline: {posenet: baseline}
    concat: {posenet: concat}
    attention: {posenet: attention}

# Test time (paper section III-E): SOA as the paper's text has it (k = 2 Adam
# steps, photometric + 0.5 geometric selection), and the released code's
# (scripts/test_kitti_vo_online.sh: --epochs 2 = look, one step, look again;
# photometric selection). Both compute the released training loss and follow
# the released loop where the paper is silent: the DispNet one frame at a time,
# and without selection (Table II) one Adam for the sequence and a step after
# every pass (test_vo_online.py --select-best 0).
adaptation:
  soa:
    iterations: 2
    loss: *released_loss
    depth_batches: frame
    reset_optimizer: when_selective
    unselected_update: every_pass
  released:
    iterations: 1
    selection_loss: photometric
    loss: *released_loss
    depth_batches: frame
    reset_optimizer: when_selective
    unselected_update: every_pass
  # the BatchNorm-only control (train-mode statistics, one look, no step); in no paper table:
  # add `attention/bn_only` to a table's methods to split SOA's gain
  bn_only:
    iterations: 0
    loss: *released_loss
    depth_batches: frame
    reset_optimizer: when_selective
    unselected_update: every_pass

evaluation:
  align: 7dof
  precision: double
  segment_lengths: [100, 200, 300, 400, 500, 600, 700, 800]   # the KITTI devkit's

tables:
  paper: config/paper_tables.yaml
  table1:
    methods: [baseline/none, baseline/soa, concat/none, concat/soa, attention/none, attention/soa]
    constant_velocity: true
    external: {}                  # e.g. SfMLearner: /path/to/sfmlearner_poses (00.txt ... 10.txt)
  table2:
    run: attention
    base: soa
    sequences: ["07", "09"]
    variants:
      - {iterations: 2, selective: true, snippet_length: 3}
      - {iterations: 2, selective: false, snippet_length: 3}
      - {iterations: 2, selective: true, snippet_length: 5}
      - {iterations: 3, selective: true, snippet_length: 3}
  table3:
    methods: [baseline/none, attention/none, attention/soa]
    constant_velocity: true
    # The K column: the KITTI footage each vKITTI2 scene clones, as dataset/sequence
    # of a prepared store (e.g. a KITTI-raw drive and camera). Set it for your download:
    #   kitti: {"01": kitti_raw/2011_09_26_drive_XXXX_02, "20": kitti_raw/...}
    kitti: {}

figures:
  attention:
    run: attention
    sequences: [kitti_odometry/09, vkitti2/Scene01_fog]
    frames: [100, 500]
    intervals: [1, 2, 4, 8]

# Per rule group (workflow/rules/common.smk has the synthetic-sized defaults):
# 832x256 frames, ResNet-50 DepthNet. Profiles may override per rule.
resources:
  prepare: {mem_mb: 2000}
  orb: {mem_mb: 2000}
  train: {threads: 8, mem_mb: 32000, runtime: 2880, gpu: 1}
  infer: {mem_mb: 8000, runtime: 60, gpu: 1}
  adapt: {mem_mb: 16000, runtime: 480, gpu: 1}
  table: {mem_mb: 4000, runtime: 120}
