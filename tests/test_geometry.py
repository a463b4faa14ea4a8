"""Geometry conventions (orbsfm.core.geometry) against exact answers."""

from __future__ import annotations

import numpy as np
import pytest

from reference_geometry import inverse_warp, relative_pose

from orbsfm.core.geometry import scale_intrinsics


def test_scaled_intrinsics_follow_cv2_resize_pixel_centres():
    import cv2

    K = np.array([[721.5377, 0, 609.5593], [0, 721.5377, 172.854], [0, 0, 1]])
    src, dst = (1242, 375), (832, 256)
    K2 = scale_intrinsics(K, src, dst)
    assert K2[0, 0] == pytest.approx(721.5377 * 832 / 1242)
    assert K2[1, 1] == pytest.approx(721.5377 * 256 / 375)
    # a bright dot at a known pixel lands, after INTER_AREA resizing, where K2 says
    img = np.zeros((375, 1242), np.float32)
    u, v = 700, 200
    img[v - 3:v + 4, u - 3:u + 4] = 1.0
    small = cv2.resize(img, dst, interpolation=cv2.INTER_AREA)
    ys, xs = np.mgrid[0:256, 0:832]
    cu, cv = (small * xs).sum() / small.sum(), (small * ys).sum() / small.sum()
    X = np.linalg.inv(K) @ np.array([u, v, 1.0])
    p = K2 @ X
    assert p[0] / p[2] == pytest.approx(cu, abs=0.02)
    assert p[1] / p[2] == pytest.approx(cv, abs=0.02)
    # the naive c' = c s would be off by (s - 1) / 2 pixels
    assert abs(K[0, 2] * 832 / 1242 - cu) > 0.15


def test_scale_intrinsics_checks_shape():
    with pytest.raises(ValueError, match=r"\(3, 3\)"):
        scale_intrinsics(np.eye(4), (10, 10), (5, 5))


def test_relative_pose_maps_points_of_a_into_b():
    rng = np.random.default_rng(0)
    from orbsfm.synth.rig import rigid, rot

    T_w_a = rigid(rot("y", 0.3), np.array([1.0, 0.0, 2.0]))
    T_w_b = rigid(rot("y", 0.5) @ rot("x", 0.1), np.array([1.5, -0.2, 3.0]))
    p_a = rng.normal(size=3)
    p_w = T_w_a[:3, :3] @ p_a + T_w_a[:3, 3]
    p_b = np.linalg.inv(T_w_b) @ np.append(p_w, 1)
    T_b_a = relative_pose(T_w_a, T_w_b)
    assert np.allclose(T_b_a[:3, :3] @ p_a + T_b_a[:3, 3], p_b[:3])


def test_inverse_warp_with_identity_returns_the_image_and_flags_out_of_view():
    rng = np.random.default_rng(1)
    img = rng.random((20, 30, 3)).astype(np.float32)
    K = np.array([[25.0, 0, 14.5], [0, 25.0, 9.5], [0, 0, 1]])
    depth = np.full((20, 30), 5.0, np.float32)
    warped, valid, z = inverse_warp(img, depth, np.eye(4), K)
    assert valid.all()
    assert np.allclose(warped, img, atol=1e-5)
    assert np.allclose(z, 5.0)
    # camera b 1 m to the right of a: a point seen at u in a is at u - f*1/5 = u - 5 in b
    T_b_a = np.eye(4)
    T_b_a[0, 3] = -1.0
    warped, valid, _ = inverse_warp(img, depth, T_b_a, K)
    assert not valid[:, :5].any() and valid[:, 5:].all()
    assert np.allclose(warped[:, 5:], img[:, :25], atol=1e-5)
