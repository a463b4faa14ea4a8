"""Deterministic synthetic driving world and a CPU ray-cast renderer with exact depth.

* :mod:`orbsfm.synth.scene`: the data types (:class:`~orbsfm.synth.scene.World`,
  :class:`~orbsfm.synth.scene.Trajectory`, textures) and the camera mount;
* :mod:`orbsfm.synth.textures`: procedural textures with mip chains;
* :mod:`orbsfm.synth.city`: a Manhattan street grid of textured boxes (buildings,
  parked cars, poles, bins);
* :mod:`orbsfm.synth.routes`: vehicle routes that drive the right-hand lane.
* :mod:`orbsfm.synth.render`: per-frame ray casting to unlit albedo, exact z-depth
  and a face-orientation class, and :func:`~orbsfm.synth.render.shade` for the
  lighting conditions ("clone", "fog", "morning", "overcast", "sunset").

They use numpy and cv2 only and never touch files.
"""
