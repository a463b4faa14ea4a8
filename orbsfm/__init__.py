"""orbsfm: a reproducible pipeline for ORB-SfMLearner (ICRA 2025).

Importing the package is cheap; heavy modules (torch, cv2, zarr) are imported
by the stage modules that need them.
"""

__version__ = "0.1.0"
