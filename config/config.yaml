# orbsfm embedded default: a synthetic world the pipeline renders itself, in the
# native KITTI-raw, KITTI odometry and Virtual KITTI 2 layouts, small enough for
# `make demo` to finish in minutes on 2 CPU cores. The same rules read real
# downloads: see config/kitti.yaml. Validated against
# workflow/schemas/config.schema.yaml.

# Where the synthetic trees are written. Present only in synthetic configs; the
# dataset roots below then point into it.
synthetic:
  root: data/synthetic
  seed: 0
  # Half KITTI's rectified 1242x375: the same field of view, rendered 2.6x faster,
  # still 4.9 x 2.9 native pixels per stored pixel at 128x64.
  native_size: [621, 188]
  kitti_raw:
    date: "2011_09_26"
    # 0002 is one of the 28 Eigen test drives: rendered like a download, and
    # left out of training by the split, as on real KITTI. Many short drives, not
    # a few long ones: each starts 8-30 m before an intersection and turns there
    # (left or right by its seed), so the training set holds 16 turns, not 4.
    drives: ["0001", "0002", "0005", "0011", "0014", "0015", "0017", "0018", "0019",
             "0022", "0028", "0032", "0035", "0039", "0051", "0057", "0060"]
    frames: 50                    # 5 s: the approach and the turn (>= 60 frames add a full stop)
  kitti_odometry:
    sequences: ["00", "01"]
    frames: 100                   # 100 frames: a turn, speed changes and a full stop
  vkitti2:
    scenes: ["01", "20"]
    conditions: [clone, fog, morning, overcast]
    frames: 60                    # 6 s: scene 01 turns right by 90 degrees, scene 20 left by 87

datasets:
  kitti_raw:
    root: data/synthetic/kitti_raw
    drives: auto                  # auto = every drive found under root (or listed by `synthetic`)
    cameras: ["02"]               # one camera: 03 repeats 02's motion at twice the rendering
    test_scenes: config/splits/eigen_test_scenes.txt
    static_frames: null           # a list like SfMLearner's static_frames.txt, or null for the OXTS rule
    min_speed_mps: 1.0            # OXTS rule: drop frames travelled at less than this speed
    val_fraction: 0.0             # every drive trains (16 turns; holding 2 out left 14); the last weights are kept
    split_seed: 8964
    odometry_mapping: config/splits/odometry_to_raw.yaml
  kitti_odometry:
    root: data/synthetic/kitti_odometry
    sequences: ["00", "01"]
    camera: 2
  vkitti2:
    root: data/synthetic/vkitti2
    scenes: ["01", "20"]
    conditions: [clone, fog, morning]
    camera: 0

# 128x64 keeps `make demo` (training included) within minutes on 2 CPU cores;
# the paper's 832x256 is in config/kitti.yaml.
prepare:
  width: 128
  height: 64
  interpolation: area
  compression: none               # none | lz4 | zstd (frame chunks; none is fastest)

# Sparse ORB per prepared frame (paper section III-C). Every value goes into
# orb_id, the folder name under orb/: a new value makes a new cache beside the old.
# Paper values except where 128x64 frames need smaller ones: nlevels 3 (64 rows
# leave room for 3 levels at scale factor 2), edge_threshold 8 and patch_size 15
# (31 px margins leave ~8 keypoints a frame at 128x64; these leave ~150).
orb:
  nfeatures: 1000
  scale_factor: 2.0
  nlevels: 3
  edge_threshold: 8
  first_level: 0
  wta_k: 2
  score_type: harris
  patch_size: 15
  fast_threshold: 20
  gray: rgb                       # rgb (true luma) | bgr (released code: RGB fed as BGR)

# Training runs (paper sections III-A..D). Each run = `defaults` updated by its
# own entry; models/{run}/ gets the checkpoints, the loss log and the resolved
# options. The synthetic default trains quarter-width networks for 400 steps,
# about 3 minutes a run on one core (docs/BENCHMARKS.md, "Learning in minutes",
# has the learning curves behind each value); config/kitti.yaml keeps the paper's.
training:
  defaults:
    depth_encoder: 18
    depth_width: 0.25             # ResNet-18 BasicBlocks at 16-128 channels, decoder 4-64
    pose_width: 0.25              # the same for every PoseNet encoder, attention (32 wide, 8 heads) and decoder
    pose_scale: [0.1, 0.1]        # [translation, rotation] output factors (SC-SfMLearner: 0.01 both):
                                  # 10x, so a short run reaches the per-frame motion in time
    pose_mirror: true             # mirrored frames give the mirrored motion by construction: without it
                                  # the short runs learn a turning bias (every route turns the same way)
    pose_antisymmetric: true      # pose(s, t) = -pose(t, s): two equal frames (a stop) give no motion, and
                                  # no bias the frames' appearance would add; after the ramp below
    antisymmetric_ramp: [50, 200] # iterations: order-blind at first (a mean forward motion bootstraps
                                  # depth), then the swap weight grows to 1 (exactly antisymmetric)
    loss_scales: 4                # photometric loss at 128x64 .. 16x8: large image motion seen small
    iterations: 400               # at 300 the outcome depends on the seed (the baseline missed the guess on 2
                                  # seeds of 2); at 400 every PoseNet beat it on every validation route, 2 seeds
                                  # (issue 12); on the test routes, 3 seeds x 2 kernel paths, at least 5 of 18
                                  # runs miss, against 1 at 600 steps, which costs 1.5x the training and more
                                  # than `make test`'s 15 minutes allow (docs/BENCHMARKS.md, "600 steps")
    batch_size: 4
    lr: 1.0e-3                    # 10x the paper's, for small networks and a short run
    warmup: 50                    # linear warm-up steps, then constant
    seed: 0
    flip: true
    weights: {photometric: 1.0, smoothness: 0.01, geometry: 0.1, arc: 0.0}  # arc: this project's arc prior, off (README)
    densify: {flag_value: 1.0, rounding: round, collisions: max_response}
    val_every: 100
    val_snippets: 32
    best: last                    # later stages read the last weights: the validation loss of a
                                  # 300-step run does not follow the pose (it is lowest before the ramp)
    checkpoint_every: 100
    num_workers: 0                # a worker process costs more than it saves at 128x64
    amp: false
    pretrained: null
  # Every run once per seed, from the same stores and ORB cache (models/{run}/ for the run's own
  # seed, models/{run}-seed{n}/ for the others); each table cell is then mean ± std over them.
  # `make demo` trains seed 0 only (DEMO_CONFIG in the Makefile).
  seeds: [0, 1, 2]
  runs:
    baseline: {posenet: baseline}
    concat: {posenet: concat}
    attention: {posenet: attention}

# Test time (paper section III-E). Every run predicts every test sequence
# without adaptation (predictions/{run}/none/) and under each named SOA setting
# (predictions/{run}/{adapt_id}/, adapt_id = a hash of the setting's options).
# Options: orbsfm.adapt.soa.SoaOptions; {} = the paper's defaults (snippets of 3,
# k = 2 Adam steps, selective, lr 1e-4, photometric + 0.5 geometric selection).
adaptation:
  # the released code's SOA (look, one Adam step, look again: k = 2 passes) rather than the
  # paper's text (2 steps, config/kitti.yaml): half the demo's adaptation time
  soa: {iterations: 1}
  # the control: train-mode BatchNorm statistics of each snippet, one look, no gradient step;
  # SOA's gain splits into what the statistics give and what the steps add
  bn_only: {iterations: 0}

evaluation:
  align: 7dof                     # the paper's protocol (kitti-odom-eval --align 7dof)
  precision: double               # double (kitti-odom-eval) | devkit (the C++ devkit's float32)
  # The synthetic test routes are 20-30 m long (100 frames with a stop), too short
  # for KITTI's 100..800 m segments: Trans. and Rot. err. use 5..20 m here
  # (recorded in every metric file and table row).
  segment_lengths: [5, 10, 15, 20]

# results/table{1,2,3}.csv (+ .md in the paper's layout, + .provenance.json).
# A method is run/adaptation: a training run, and `none` or a setting above.
tables:
  paper: config/paper_tables.yaml
  table1:                         # KITTI odometry sequences (here: the synthetic ones)
    methods: [baseline/none, baseline/bn_only, baseline/soa, concat/none, concat/bn_only, concat/soa,
              attention/none, attention/bn_only, attention/soa]
    constant_velocity: true       # the straight-line guess every method must beat
    external: {}                  # label: folder of NN.txt pose files (another method's results)
  table2:                         # SOA ablation of one run (paper: attention on 07 and 09)
    run: attention
    base: soa
    sequences: ["01"]             # one route (its 90-degree turn), to keep the ablation's 4 extra SOA runs short
    variants:                     # each = `base` updated; frames = snippet_length
      - {iterations: 2, selective: true, snippet_length: 3}
      - {iterations: 2, selective: false, snippet_length: 3}
      - {iterations: 2, selective: true, snippet_length: 5}
      - {iterations: 3, selective: true, snippet_length: 3}
      - {iterations: 0, selective: true, snippet_length: 3}   # the BatchNorm-only control
  table3:                         # vKITTI2 scenes x conditions
    methods: [baseline/none, attention/none, attention/bn_only, attention/soa]
    constant_velocity: true
    kitti: {}                     # scene: dataset/sequence of the KITTI footage it clones (K column); none synthetic

# results/figures/: trajectories of every table sequence, and attention overlays.
figures:
  attention:
    run: attention
    sequences: [kitti_odometry/00]
    frames: [30, 70]              # overlays on frames n (paper Fig. 4)
    intervals: [1, 2, 4, 8]       # frame-interval study: frames n and n + k (paper Fig. 5)

# Two single-threaded trainings side by side use 2 cores better than one
# two-threaded training after another (small networks scale poorly across threads).
resources:
  train: {threads: 1}
