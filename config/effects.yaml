# The synthetic world with what real driving has (orbsfm/synth/effects.py; README, "What the
# world holds"): every `synthetic.effects` knob on, and the 600 training steps it was tuned
# with on the validation routes (docs/BENCHMARKS.md, "The world with the effects on").
# Merged over config/config.yaml like any --configfile, with one training seed as `make demo`:
#   snakemake --cores all demo --configfile config/effects.yaml
# It writes the default's folders (data/, prepared/, models/, ...): run it in its own clone,
# or with --directory, to keep the clean world's outputs. Not the default yet: the attention
# PoseNet does not learn every seed here (2 of 3 miss the guess on one validation route).
synthetic:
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

training:
  defaults:
    iterations: 600               # 400 missed the guess for 2 of 3 PoseNets with most of these on (BENCHMARKS)
  seeds: [0]
