"""Geometry proof figures: warp frame t+1 into t with rendered depth and GT pose,
through the readers (pykitti for KITTI), per layout; prints the mean absolute error
per pair on a 0..1 scale (tests/test_layouts.py asserts < 0.02).

    .venv/bin/python benchmarks/geometry_proof.py
"""
import tempfile, numpy as np
from pathlib import Path
from orbsfm.synth import layouts
from orbsfm.io import kitti_raw, kitti_odometry, vkitti2
from orbsfm.io.images import read_rgb, read_depth_png
from orbsfm.core.geometry import photometric_check, relative_pose
root = Path(tempfile.mkdtemp(prefix="orbsfm-proof-"))
layouts.write_kitti_raw_calib(root/"kr/2011_09_26"); layouts.write_kitti_raw_drive(root/"kr/2011_09_26/2011_09_26_drive_0001_sync", layouts.make_drive(11, 4))
layouts.write_kitti_odometry(root/"ko", "00", layouts.make_drive(12, 4))
layouts.write_vkitti2_scene(root/"vk/Scene01", layouts.make_drive(13, 4, stops=False), ["clone"])
def proof(src, dps, scale, inv=(0,)):
    out=[]
    for t in range(len(src.frames)-1):
        e,_ = photometric_check(read_rgb(src.frames[t]), read_depth_png(dps[t],scale,inv), read_rgb(src.frames[t+1]), read_depth_png(dps[t+1],scale,inv), relative_pose(src.poses[t], src.poses[t+1]), src.K)
        out.append(e)
    return np.round(out,4)
for cam in ("02","03"):
    s = kitti_raw.read_drive(root/"kr", "2011_09_26_drive_0001", cam)
    print("kitti_raw", cam, proof(s, [root/f"kr/2011_09_26/2011_09_26_drive_0001_sync/proj_depth/groundtruth/image_{cam}/{i}.png" for i in s.frame_ids], 256.0))
s = kitti_odometry.read_sequence(root/"ko","00",2); print("odometry", proof(s, [root/f"ko/sequences/00/depth_2/{i}.png" for i in s.frame_ids], 256.0))
s = vkitti2.read_scene(root/"vk","01","clone"); print("vkitti2", proof(s, s.depth_frames, 100.0, (65535,)))
import shutil; shutil.rmtree(root)
