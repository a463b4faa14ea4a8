# The workflow's test world (the snakemake-workflows `.test/` convention): a
# tiny synthetic world, 2-step trainings and 1-step SOA, so that the whole DAG
# (three layouts, two runs, Tables I-III, figures) runs in about two minutes.
# Merged over config/config.yaml like any --configfile; it writes the same
# folders as the default (data/, prepared/, models/, results/ ...):
#   snakemake --cores 2 --configfile .test/config/config.yaml
# tests/test_workflow.py runs it in a copy of the repository.
synthetic:
  root: data/synthetic
  seed: 3
  native_size: [621, 188]
  kitti_raw:
    date: '2011_09_26'
    drives: ['0001', '0002', '0005']
    frames: 5
  kitti_odometry:
    sequences: ['00']
    frames: 5
  vkitti2:
    scenes: ['01']
    conditions: [clone, fog]
    frames: 5
datasets:
  kitti_raw:
    root: data/synthetic/kitti_raw
    drives: auto
    cameras: ['02', '03']
    test_scenes: config/splits/eigen_test_scenes.txt
    static_frames: null
    min_speed_mps: 0.5
    val_fraction: 0.1
    split_seed: 8964
    odometry_mapping: config/splits/odometry_to_raw.yaml
  kitti_odometry:
    root: data/synthetic/kitti_odometry
    sequences: ['00']
    camera: 2
  vkitti2:
    root: data/synthetic/vkitti2
    scenes: ['01']
    conditions: [clone, fog]
    camera: 0
prepare: {width: 128, height: 64, interpolation: area}
# the synthetic default's ORB values for 64-row frames
orb: {nfeatures: 1000, scale_factor: 2.0, nlevels: 3, edge_threshold: 8, first_level: 0, wta_k: 2, score_type: harris,
  patch_size: 15, fast_threshold: 20, gray: rgb}
training:
  defaults: {depth_encoder: 18, iterations: 2, batch_size: 2, num_workers: 0, val_every: 2, val_snippets: 2, checkpoint_every: 1}
  seeds: [0]                    # one training a run (tests/test_workflow.py plans two seeds in a dry run)
  runs:
    baseline: {posenet: baseline}
    attention: {posenet: attention}
adaptation:
  soa: {iterations: 1}           # one step between two looks: the cheapest real SOA
tables:
  paper: config/paper_tables.yaml
  table1:
    methods: [baseline/none, baseline/soa, attention/none, attention/soa]
    constant_velocity: true
  table2:
    run: attention
    base: soa
    sequences: ['00']
    # the first variant is `soa` itself (no new job); the second turns selection off
    variants:
    - {selective: true}
    - {selective: false}
  table3:
    methods: [baseline/none, attention/none, attention/soa]
    constant_velocity: true
figures:
  attention:
    run: attention
    sequences: [kitti_odometry/00]
    frames: [0, 2]
    intervals: [1, 3]
