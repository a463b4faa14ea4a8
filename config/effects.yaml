# The synthetic world with what real driving has (orbsfm/synth/effects.py; README, "What the
# world holds"): every `synthetic.effects` knob on, and the training tuned for it on the validation
# routes (docs/BENCHMARKS.md, "The world with the effects on"): drives of 100 frames with their stops,
# `still_share` 0.3 from step 300 and 1200 steps, three times the default's 400.
# Merged over config/config.yaml like any --configfile, with one training seed as `make demo`:
#   snakemake --cores all demo --configfile config/effects.yaml
# It writes the default's folders (data/, prepared/, models/, ...): run it in its own clone,
# or with --directory, to keep the clean world's outputs. Not the default: the learning goals are not
# met on every seed and kernel path here, and a training took 6-12 minutes beside another (the goal: 3).
synthetic:
  kitti_raw:
    frames: 100                   # 10 s a drive: the approach, the turn and a full stop, as the routes have
  effects:
    exposure: 0.05                # auto-exposure: per-frame log gain, an AR(1) walk of this std (1 s)
    noise: 2.0                    # sensor noise std, 8-bit levels: a stop's frames are no longer equal
    suspension: 0.5               # body pitch and roll from the suspension and road bumps, degrees
    heave: 0.02                   # body heave, m
    grade: 0.04                   # a rolling ground, slopes up to 4 %: the height changes along a route
    sway: 0.2                     # lateral wander in the lane, m
    blur: 0.01                    # motion blur: a 10 ms exposure
    traffic: 3                    # vehicles that drive, per route, with a dynamic mask per frame
    sun_drift: 1.0                # the sun turning, degrees a second: each wall's light changes
    low_texture: 0.2              # share of walls painted plain
    repetitive: 0.1               # share of walls with one tile repeated exactly

datasets:
  kitti_raw:
    min_speed_mps: 0.0            # keep the stops: with sensor noise "no motion" has to be learned from them

training:
  defaults:
    iterations: 1200              # 600: 0.44 +- 0.08 of the guess (baseline, 5 seeds), 0.63 +- 0.19 unvectorised;
                                  # 1200: 0.33 +- 0.04 and 0.42 +- 0.18 (BENCHMARKS)
    loss: {still_share: 0.3, still_share_from: 300}  # a sample whose auto-mask keeps < 30 % of its pixels
                                  # is taken for a still camera and keeps them all (from step 300)
  seeds: [0]
