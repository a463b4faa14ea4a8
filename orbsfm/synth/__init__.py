"""Deterministic synthetic driving world and a CPU ray-cast renderer with exact depth.

* :mod:`orbsfm.synth.world`: a Manhattan street grid of textured boxes (buildings,
  parked cars, poles), procedural textures with mip chains, and vehicle routes
  (:class:`~orbsfm.synth.world.Trajectory`) that drive the right-hand lane.
* :mod:`orbsfm.synth.render`: per-frame ray casting to unlit albedo, exact z-depth
  and a face-orientation class, and :func:`~orbsfm.synth.render.shade` for the
  lighting conditions ("clone", "fog", "morning", "overcast", "sunset").

Both modules use numpy and cv2 only and never touch files.
"""
