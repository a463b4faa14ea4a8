$schema: "https://json-schema.org/draft/2020-12/schema"
description: orbsfm workflow configuration (config/config.yaml, config/kitti.yaml)
type: object
additionalProperties: false
required: [datasets, prepare, orb]

$defs:
  loss:
    type: object
    additionalProperties: false
    description: "how the self-supervised loss is computed (orbsfm.models.loss_options.LossOptions; README, 'Released behaviours')"
    properties:
      images: {enum: [unit, normalised], description: "frames the loss compares: [0, 1], or the networks' (x - 0.45) / 0.225 (released)"}
      ssim: {type: boolean, description: "0.15 L1 + 0.85 SSIM (else L1 alone)"}
      self_mask: {type: boolean, description: "weight the photometric error by 1 - depth difference"}
      auto_mask: {type: boolean, description: "ignore pixels the warp does not improve (monodepth2's auto-mask); off lets still frames teach 'no motion'"}
      still_share: {type: number, minimum: 0, exclusiveMaximum: 1, description: "with auto_mask, a sample whose auto-mask keeps less than this share of its pixels is taken for a still camera and keeps them all (0: off)"}
      still_share_from: {type: integer, minimum: 0, description: "the training iteration from which still_share applies"}
      identity_clamp: {type: boolean, description: "clamp the unwarped error to [0, 1] as the warped one (released: not)"}
      grid: {enum: [aligned, half_pixel], description: "sampling grid: consistent, or normalised for align_corners=True and sampled with False (released)"}
      in_image: {enum: [tolerant, strict], description: "in-image test: 1e-3 px tolerance and z > 1e-3, or exact with z clamped (released)"}
      padding: {enum: [border, zeros], description: "grid_sample padding (released train.sh: border)"}
      zeros_outside: {enum: [bilinear, exact], description: "with zeros padding, out-of-range samples mixed bilinearly or exactly 0 (released)"}
      smooth: {enum: [disparity, depth], description: "edge-aware smoothness on mean-normalised disparity, or depth (released)"}
      min_mask_entries: {type: integer, minimum: 0, description: "a masked mean counts only above this many mask entries, else 0 with no gradient (released: 10000)"}
      scale_mode: {enum: [images, upsampled_depth], description: "several loss scales: downsampled frames, averaged; or depth upsampled to full size, summed, smoothness at scale 0 (released)"}
  run:
    type: object
    additionalProperties: false
    properties:
      posenet: {enum: [baseline, concat, attention]}
      depth_encoder: {enum: [18, 50]}
      depth_width: {type: number, exclusiveMinimum: 0, maximum: 1, description: "channel multiplier of the ResNet-18 DepthNet (1 = the paper's)"}
      pose_width: {type: number, exclusiveMinimum: 0, maximum: 1, description: "channel multiplier of the PoseNet encoders, attention and decoder (1 = the paper's)"}
      pose_scale: {type: array, items: {type: number, exclusiveMinimum: 0}, minItems: 2, maxItems: 2, description: "[translation, rotation] factors on the PoseNet output (SC-SfMLearner: 0.01 both)"}
      pose_mirror: {type: boolean, description: "PoseNet output for mirrored frames is the mirrored motion, by construction"}
      antisymmetric_ramp: {type: array, items: {type: integer, minimum: 0}, minItems: 2, maxItems: 2, description: "[start, end] iterations over which an antisymmetric PoseNet's swap weight grows from 0 to 1"}
      pose_antisymmetric: {type: boolean, description: "PoseNet output for (s, t) is minus its output for (t, s), by construction"}
      iterations: {type: integer, minimum: 1}
      batch_size: {type: integer, minimum: 1}
      lr: {type: number, exclusiveMinimum: 0}
      loss: {$ref: "#/$defs/loss"}
      flip_cx: {enum: [w-1-cx, w-cx], description: "principal point of a flipped frame: the mirror of pixel centres, or w - cx (released)"}
      depth_batches: {enum: [snippet, frame], description: "DepthNet on all frames as one batch, or one frame position at a time, target first (released)"}
      pose_shared_squeeze: {type: boolean, description: "one squeeze conv for both inputs of the attention PoseNet's decoder (released), else one each"}
      loss_scales: {type: integer, minimum: 1, maximum: 4, description: "photometric loss at the DepthNet's 1..4 finest scales (SfMLearner); 1 = SC-SfMLearner"}
      warmup: {type: integer, minimum: 0, description: "iterations of linear learning-rate warm-up"}
      lr_schedule: {enum: [constant, cosine], description: "after the warm-up: constant, or a cosine decay to 0"}
      seed: {type: integer, minimum: 0}
      flip: {type: boolean}
      jitter:
        type: object
        additionalProperties: false
        description: "colour jitter of the networks' inputs in training, monodepth2's (the losses compare the stored frames); p 0 = off"
        properties:
          p: {type: number, minimum: 0, maximum: 1, description: probability that a snippet is jittered}
          brightness: {type: number, minimum: 0, exclusiveMaximum: 1}
          contrast: {type: number, minimum: 0, exclusiveMaximum: 1}
          saturation: {type: number, minimum: 0, exclusiveMaximum: 1}
          hue: {type: number, minimum: 0, maximum: 0.5, description: "a shift in [-hue, hue] turns of the colour wheel"}
      still:
        type: object
        additionalProperties: false
        description: "still pairs (this project's): each target frame beside a copy of itself under its own noise and gain, whose motion is none; weight 0 = off"
        properties:
          weight: {type: number, minimum: 0, description: "times mean |pose| of the still pairs over the real pairs'"}
          noise: {type: number, minimum: 0, description: "sensor noise std, 8-bit levels"}
          gain: {type: number, minimum: 0, description: "std of the log gain of each view"}
      weights:
        type: object
        additionalProperties: false
        properties:
          photometric: {type: number, minimum: 0}
          smoothness: {type: number, minimum: 0}
          geometry: {type: number, minimum: 0}
          arc: {type: number, minimum: 0, description: "the arc prior (this project's): each translation on the chord its rotation implies; 0 = off"}
      arc_from: {type: integer, minimum: 0, description: "the training iteration from which weights.arc applies"}
      densify:
        type: object
        additionalProperties: false
        properties:
          flag_value: {type: number, exclusiveMinimum: 0, maximum: 1}
          rounding: {enum: [round, trunc]}
          collisions: {enum: [max_response, last]}
      val_every: {type: integer, minimum: 1}
      best: {enum: [val, last], description: "checkpoint_best.pt: the lowest validation loss (val), or the last weights (last)"}
      val_snippets: {type: integer, minimum: 1}
      checkpoint_every: {type: integer, minimum: 1}
      num_workers: {type: integer, minimum: 0}
      amp: {type: boolean}
      pretrained: {type: [string, "null"], description: local torchvision ImageNet weights file}
  method:
    type: string
    pattern: "^[A-Za-z0-9_-]+/[A-Za-z0-9_-]+$"
    description: "run/adaptation: a training run and `none` or a setting named under `adaptation`"
  soa:
    type: object
    additionalProperties: false
    description: selective online adaptation knobs (orbsfm.adapt.soa.SoaOptions; defaults = the paper)
    properties:
      snippet_length: {type: integer, minimum: 2}
      iterations: {type: integer, minimum: 0, description: "Adam steps per snippet, k (k + 1 passes)"}
      selective: {type: boolean}
      lr: {type: number, exclusiveMinimum: 0}
      selection_loss: {enum: [photometric+geometry, photometric]}
      selection_geometry_weight: {type: number, minimum: 0}
      weights:
        type: object
        additionalProperties: false
        properties:
          photometric: {type: number, minimum: 0}
          smoothness: {type: number, minimum: 0}
          geometry: {type: number, minimum: 0}
          arc: {type: number, minimum: 0, description: "the arc prior in the update step (training.defaults.weights.arc)"}
      loss: {$ref: "#/$defs/loss"}
      depth_batches: {enum: [snippet, frame], description: "DepthNet on the snippet as one batch, or one frame at a time, target first (released)"}
      adapt: {enum: [all, decoders, except_encoders], description: "all parameters; the decoders only (released --part); or all but the encoders"}
      reset_optimizer: {enum: [snippet, sequence, when_selective], description: "a new Adam per snippet, one per sequence, or per snippet only with selection (released)"}
      unselected_update: {enum: [drop_last, every_pass], description: "without selection: no step after the last pass, or a step after every pass and the pose from one more look (released)"}
      batchnorm: {enum: [train, eval]}
      pairs: {enum: [target_first, consecutive]}
  size:
    type: array
    items: {type: integer, minimum: 16, maximum: 4096}
    minItems: 2
    maxItems: 2
    description: "[width, height] in pixels"
  two_digits:
    type: string
    pattern: "^[0-9]{2}$"
  drive_number:
    type: string
    pattern: "^[0-9]{4}$"

properties:
  synthetic:
    description: Render a synthetic world in the three native layouts under `root` (null = real data only).
    type: [object, "null"]
    additionalProperties: false
    required: [root, seed, native_size, kitti_raw, kitti_odometry, vkitti2]
    properties:
      root: {type: string, description: folder the synthetic trees are written to}
      seed: {type: integer, minimum: 0}
      native_size: {$ref: "#/$defs/size"}
      effects:
        description: >-
          what real driving has that a clean render lacks (orbsfm/synth/effects.py), each a
          deterministic function of the sequence seed and frame, 0 = off
        type: object
        additionalProperties: false
        properties:
          exposure: {type: number, minimum: 0, description: "std of the per-frame log camera gain (an AR(1) walk, 1 s)"}
          noise: {type: number, minimum: 0, description: "sensor noise std, 8-bit levels"}
          suspension: {type: number, minimum: 0, description: "body pitch and roll amplitude, degrees"}
          heave: {type: number, minimum: 0, description: "body heave amplitude, metres"}
          bump_every_m: {type: number, exclusiveMinimum: 0, description: "mean distance between road bumps"}
          traffic: {type: integer, minimum: 0, description: "vehicles that drive per route, with a dynamic mask per frame"}
          sun_drift: {type: number, minimum: 0, description: "the sun's azimuth turning, degrees a second"}
          low_texture: {type: number, minimum: 0, maximum: 1, description: "share of building walls painted plain"}
          repetitive: {type: number, minimum: 0, maximum: 1, description: "share of building walls with one tile repeated exactly"}
          grade: {type: number, minimum: 0, maximum: 0.15, description: "steepest slope of a rolling terrain, rise over run"}
          sway: {type: number, minimum: 0, description: "lateral wander in the lane, metres"}
          blur: {type: number, minimum: 0, exclusiveMaximum: 0.1, description: "motion blur: the exposure time, seconds"}
      kitti_raw:
        type: object
        additionalProperties: false
        required: [date, drives, frames]
        properties:
          date: {type: string, pattern: "^[0-9]{4}_[0-9]{2}_[0-9]{2}$"}
          drives: {type: array, items: {$ref: "#/$defs/drive_number"}, minItems: 1, uniqueItems: true}
          frames: {type: integer, minimum: 3}
      kitti_odometry:
        type: object
        additionalProperties: false
        required: [sequences, frames]
        properties:
          sequences: {type: array, items: {$ref: "#/$defs/two_digits"}, minItems: 1, uniqueItems: true}
          frames: {type: integer, minimum: 3}
      vkitti2:
        type: object
        additionalProperties: false
        required: [scenes, conditions, frames]
        properties:
          scenes: {type: array, items: {$ref: "#/$defs/two_digits"}, minItems: 1, uniqueItems: true}
          conditions:
            type: array
            minItems: 1
            uniqueItems: true
            items: {enum: [clone, fog, morning, overcast, sunset]}
          frames: {type: integer, minimum: 3}

  datasets:
    type: object
    additionalProperties: false
    properties:
      kitti_raw:
        type: object
        additionalProperties: false
        required: [root, drives, cameras, test_scenes, static_frames, min_speed_mps, val_fraction, split_seed, odometry_mapping]
        properties:
          root: {type: string, description: "KITTI-raw root holding {date}/{date}_drive_NNNN_sync"}
          drives:
            description: "'auto' (all drives under root) or a list like 2011_09_26_drive_0001"
            oneOf:
              - {const: auto}
              - type: array
                minItems: 1
                uniqueItems: true
                items: {type: string, pattern: "^[0-9]{4}_[0-9]{2}_[0-9]{2}_drive_[0-9]{4}$"}
          cameras:
            type: array
            minItems: 1
            uniqueItems: true
            items: {enum: ["00", "01", "02", "03"]}
          test_scenes: {type: string, description: drives excluded from training (Eigen test split)}
          static_frames: {type: [string, "null"], description: "static-frame list (date drive frame), or null for the OXTS speed rule"}
          min_speed_mps: {type: number, minimum: 0}
          val_fraction: {type: number, minimum: 0, exclusiveMaximum: 1}
          split_seed: {type: integer}
          odometry_mapping: {type: string}
      kitti_odometry:
        type: object
        additionalProperties: false
        required: [root, sequences, camera]
        properties:
          root: {type: string, description: "KITTI odometry root holding sequences/NN and poses/NN.txt"}
          sequences: {type: array, items: {$ref: "#/$defs/two_digits"}, minItems: 1, uniqueItems: true}
          camera: {enum: [0, 1, 2, 3]}
      vkitti2:
        type: object
        additionalProperties: false
        required: [root, scenes, conditions, camera]
        properties:
          root: {type: string, description: "Virtual KITTI 2 root holding SceneNN/condition"}
          scenes: {type: array, items: {$ref: "#/$defs/two_digits"}, minItems: 1, uniqueItems: true}
          conditions:
            type: array
            minItems: 1
            uniqueItems: true
            items: {type: string, pattern: "^[A-Za-z0-9_-]+$"}
          camera: {enum: [0, 1]}

  prepare:
    type: object
    additionalProperties: false
    required: [width, height, interpolation]
    properties:
      compression: {enum: [none, lz4, zstd], default: none, description: "codec of the frame chunks"}
      # the DepthNet's decoder pads its 1/32 scale by a pixel a side: at least 2 pixels there
      width: {type: integer, minimum: 64, maximum: 4096, multipleOf: 32}
      height: {type: integer, minimum: 64, maximum: 4096, multipleOf: 32}
      interpolation: {enum: [area, linear, cubic]}

  orb:
    description: OpenCV ORB settings (cv2.ORB_create); all of them form orb_id
    type: object
    additionalProperties: false
    required: [nfeatures, scale_factor, nlevels, edge_threshold, first_level, wta_k, score_type, patch_size, fast_threshold, gray]
    properties:
      nfeatures: {type: integer, minimum: 1, maximum: 100000}
      scale_factor: {type: number, exclusiveMinimum: 1}
      nlevels: {type: integer, minimum: 1, maximum: 16}
      edge_threshold: {type: integer, minimum: 0}
      first_level: {type: integer, minimum: 0}
      wta_k: {const: 2, description: "32 descriptor bytes of 8 bits (the 33-channel tensor)"}
      score_type: {enum: [harris, fast]}
      patch_size: {type: integer, minimum: 2}
      fast_threshold: {type: integer, minimum: 0}
      gray: {enum: [rgb, bgr], description: "rgb: true luma; bgr: the released code's quirk"}

  training:
    description: training runs; each run is `defaults` updated by its own entry
    type: object
    additionalProperties: false
    required: [defaults, runs]
    properties:
      defaults: {$ref: "#/$defs/run"}
      seeds:
        description: >-
          train every run once per seed, from the same prepared stores and ORB cache; the run's own
          seed keeps its folder (models/{run}/), the others go to models/{run}-seed{n}/; the tables
          give each cell as mean and standard deviation over the seeds
        type: array
        minItems: 1
        items: {type: integer, minimum: 0}
      runs:
        type: object
        minProperties: 1
        propertyNames: {pattern: "^[A-Za-z0-9_-]+$", not: {enum: [constant_velocity, external]}}
        additionalProperties: {$ref: "#/$defs/run"}

  adaptation:
    description: named SOA settings; each one's adapt_id (a hash of its options) names predictions/{run}/{adapt_id}/
    type: object
    minProperties: 1
    propertyNames: {pattern: "^[A-Za-z0-9_-]+$"}
    additionalProperties: {$ref: "#/$defs/soa"}

  evaluation:
    type: object
    additionalProperties: false
    required: [align, precision]
    properties:
      align: {enum: [none, scale, 6dof, 7dof], description: "alignment before the metrics (paper: 7dof)"}
      precision: {enum: [double, devkit], description: "double: kitti-odom-eval; devkit: the C++ devkit's floats"}
      segment_lengths:
        type: array
        minItems: 1
        items: {type: number, exclusiveMinimum: 0}
        description: "segment lengths (m) of Trans. err. and Rot. err.; KITTI: 100 ... 800"

  tables:
    description: what results/table{1,2,3}.csv hold (DESIGN.md section 9)
    type: object
    additionalProperties: false
    properties:
      paper: {type: string, description: "the paper's own Tables I-III (config/paper_tables.yaml)"}
      table1:
        type: object
        additionalProperties: false
        required: [methods]
        properties:
          methods:
            type: array
            minItems: 1
            items: {$ref: "#/$defs/method"}
          constant_velocity: {type: boolean, description: "add the straight-line constant-velocity guess as a reference row"}
          external:
            type: object
            description: "label -> folder of KITTI pose files NN.txt (e.g. another method's results), evaluated by the same code"
            propertyNames: {pattern: "^[A-Za-z0-9_ ()+.-]+$"}
            additionalProperties: {type: string}
      table2:
        type: object
        additionalProperties: false
        required: [run, base, sequences, variants]
        properties:
          run: {type: string, description: "the training run adapted (paper: attention)"}
          base: {type: string, description: "the adaptation setting the variants modify"}
          sequences: {type: array, minItems: 1, items: {$ref: "#/$defs/two_digits"}}
          variants:
            type: array
            minItems: 1
            items:
              type: object
              additionalProperties: false
              properties:
                iterations: {type: integer, minimum: 0}
                selective: {type: boolean}
                snippet_length: {type: integer, minimum: 2}
      table3:
        type: object
        additionalProperties: false
        required: [methods]
        properties:
          methods:
            type: array
            minItems: 1
            items: {$ref: "#/$defs/method"}
          constant_velocity: {type: boolean}
          kitti:
            type: object
            description: "scene -> dataset/sequence of the real KITTI footage the scene clones (the K column); {} = no K column"
            propertyNames: {$ref: "#/$defs/two_digits"}
            additionalProperties: {type: string, pattern: "^(kitti_odometry|kitti_raw)/[A-Za-z0-9_]+$"}

  figures:
    type: object
    additionalProperties: false
    properties:
      attention:
        type: object
        additionalProperties: false
        required: [run, sequences, frames, intervals]
        properties:
          run: {type: string, description: "a run with the attention PoseNet"}
          sequences: {type: array, items: {type: string, pattern: "^(kitti_odometry|vkitti2)/[A-Za-z0-9_]+$"}}
          frames: {type: array, minItems: 1, items: {type: integer, minimum: 0}, description: "frames n of the overlays"}
          intervals: {type: array, minItems: 1, items: {type: integer, minimum: 1}, description: "k - n of the frame-interval study"}

  imported:
    description: "runs whose weights are the authors' released checkpoints (orbsfm import-checkpoint), not trained here"
    type: object
    propertyNames: {pattern: "^[A-Za-z0-9_-]+$", not: {enum: [constant_velocity, external]}}
    additionalProperties:
      type: object
      additionalProperties: false
      required: [pose, disp]
      properties:
        pose: {type: string, description: "released exp_pose_*.pth.tar"}
        disp: {type: string, description: "released dispnet_*.pth.tar"}
        posenet: {enum: [baseline, concat, attention], description: "default attention"}
        depth_encoder: {enum: [18, 50], description: "default 50 (the released DispNet)"}

  resources:
    description: "per rule group: threads, mem_mb, runtime (min), gpu (workflow/rules/common.smk has the defaults)"
    type: object
    additionalProperties: false
    propertyNames: {enum: [synth, prepare, orb, train, infer, adapt, evaluate, table, figures]}
    patternProperties:
      ".*":
        type: object
        additionalProperties: false
        properties:
          threads: {type: integer, minimum: 1}
          mem_mb: {type: integer, minimum: 1}
          runtime: {type: integer, minimum: 1}
          gpu: {type: integer, minimum: 0}
