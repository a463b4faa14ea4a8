"""Differentiable camera geometry for the self-supervised losses (torch).

Conventions (same as :mod:`orbsfm.core.geometry`): KITTI/OpenCV camera frame
(x right, y down, z forward); pixel (u, v) has its centre at integer
coordinates, so a pixel coordinate u maps to grid_sample's normalised
``x = 2 u / (W - 1) - 1`` with ``align_corners=True``.

Pose vectors (SC-SfMLearner, ``rotation_mode='euler'``): (B, 6) =
``[tx, ty, tz, rx, ry, rz]``, radians, with

    R = Rx(rx) @ Ry(ry) @ Rz(rz)

    Rx = [[1, 0, 0], [0, cx, -sx], [0, sx, cx]]
    Ry = [[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]]
    Rz = [[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]]

(SC-SfMLearner's ``euler2mat``: ``xmat @ ymat @ zmat``). The vector of a
target -> reference pair maps target-camera points into the reference camera:
``p_ref = R p_tgt + t``, i.e. its matrix is ``T_ref_tgt = inv(T_w_ref) @ T_w_tgt``.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from orbsfm.errors import InvalidValueError

Z_EPS = 1e-3  # smallest z treated as in front of the camera (SC-SfMLearner clamps z at 1e-3)
PADDING_MODES = ("border", "zeros")
GRIDS = ("aligned", "half_pixel")
IN_IMAGE = ("tolerant", "strict")


def _shape_error(name: str, expected: str, x: torch.Tensor) -> ValueError:
    return ValueError(f"{name} must have shape {expected}, got {tuple(x.shape)}")


def check_shape(name: str, x: torch.Tensor, expected: str, dims: int, fixed: dict[int, int] | None = None) -> None:
    """Raise naming ``name`` and its ``expected`` shape unless ``x`` is a tensor of ``dims``
    dimensions with ``fixed`` {axis: size}."""
    if not isinstance(x, torch.Tensor) or x.dim() != dims:
        raise _shape_error(name, expected, x if isinstance(x, torch.Tensor) else torch.as_tensor(x))
    for axis, size in (fixed or {}).items():
        if x.shape[axis] != size:
            raise _shape_error(name, expected, x)


def _check_padding(padding_mode: str) -> None:
    if padding_mode not in PADDING_MODES:
        raise InvalidValueError(f"padding_mode must be one of {PADDING_MODES}, got {padding_mode!r}")


def euler2mat(angles: torch.Tensor) -> torch.Tensor:
    """Rotation matrices from Euler angles, ``R = Rx(rx) @ Ry(ry) @ Rz(rz)``.

    Args:
        angles: (B, 3) = [rx, ry, rz] in radians.

    Returns:
        (B, 3, 3).
    """
    check_shape("angles", angles, "(B, 3)", 2, {1: 3})
    x, y, z = angles[:, 0], angles[:, 1], angles[:, 2]
    zeros = torch.zeros_like(x)
    ones = torch.ones_like(x)
    cx, sx, cy, sy, cz, sz = x.cos(), x.sin(), y.cos(), y.sin(), z.cos(), z.sin()
    xmat = torch.stack([ones, zeros, zeros, zeros, cx, -sx, zeros, sx, cx], 1).view(-1, 3, 3)
    ymat = torch.stack([cy, zeros, sy, zeros, ones, zeros, -sy, zeros, cy], 1).view(-1, 3, 3)
    zmat = torch.stack([cz, -sz, zeros, sz, cz, zeros, zeros, zeros, ones], 1).view(-1, 3, 3)
    return xmat @ ymat @ zmat


def mat2euler(R: torch.Tensor) -> torch.Tensor:
    """Inverse of :func:`euler2mat` (ry in [-pi/2, pi/2]).

    With ``R = Rx Ry Rz``: ``R[0, 2] = sin ry``, ``(R[0, 0], R[0, 1]) = cos ry (cos rz, -sin rz)``,
    ``(R[2, 2], R[1, 2]) = cos ry (cos rx, -sin rx)``.

    Args:
        R: (B, 3, 3) rotation matrices.

    Returns:
        (B, 3) = [rx, ry, rz].
    """
    check_shape("R", R, "(B, 3, 3)", 3, {1: 3, 2: 3})
    rx = torch.atan2(-R[:, 1, 2], R[:, 2, 2])
    ry = torch.atan2(R[:, 0, 2], torch.sqrt(R[:, 0, 0] ** 2 + R[:, 0, 1] ** 2))
    rz = torch.atan2(-R[:, 0, 1], R[:, 0, 0])
    return torch.stack([rx, ry, rz], 1)


def pose_vec2mat(vec: torch.Tensor) -> torch.Tensor:
    """(B, 6) = [tx, ty, tz, rx, ry, rz] -> (B, 3, 4) = [R | t], ``R = Rx Ry Rz``."""
    check_shape("vec", vec, "(B, 6)", 2, {1: 6})
    return torch.cat([euler2mat(vec[:, 3:]), vec[:, :3, None]], dim=2)


def mat2pose_vec(T: torch.Tensor) -> torch.Tensor:
    """(B, 3, 4) or (B, 4, 4) [R | t] -> (B, 6) = [tx, ty, tz, rx, ry, rz] (inverse of :func:`pose_vec2mat`)."""
    if not isinstance(T, torch.Tensor) or T.dim() != 3 or T.shape[1] not in (3, 4) or T.shape[2] != 4:
        raise _shape_error("T", "(B, 3, 4) or (B, 4, 4)", torch.as_tensor(T))
    return torch.cat([T[:, :3, 3], mat2euler(T[:, :3, :3])], dim=1)


def to_homogeneous(T: torch.Tensor) -> torch.Tensor:
    """(B, 3, 4) -> (B, 4, 4) with last row [0, 0, 0, 1]."""
    check_shape("T", T, "(B, 3, 4)", 3, {1: 3, 2: 4})
    row = torch.zeros(T.shape[0], 1, 4, device=T.device, dtype=T.dtype)
    row[:, 0, 3] = 1
    return torch.cat([T, row], dim=1)


def pixel_grid(h: int, w: int, device: torch.device | str | None = None,
               dtype: torch.dtype = torch.float32) -> torch.Tensor:
    """Homogeneous pixel coordinates: (3, H, W) with rows u (column), v (row), 1."""
    v, u = torch.meshgrid(torch.arange(h, device=device, dtype=dtype),
                          torch.arange(w, device=device, dtype=dtype), indexing="ij")
    return torch.stack([u, v, torch.ones_like(u)], 0)


def backproject(depth: torch.Tensor, K_inv: torch.Tensor) -> torch.Tensor:
    """Camera points of every pixel, ``X = depth * K_inv @ [u, v, 1]``.

    Args:
        depth: (B, 1, H, W) z-depth.
        K_inv: (B, 3, 3) inverse intrinsics.

    Returns:
        (B, 3, H, W) points in the camera frame.
    """
    check_shape("depth", depth, "(B, 1, H, W)", 4, {1: 1})
    check_shape("K_inv", K_inv, "(B, 3, 3)", 3, {0: depth.shape[0], 1: 3, 2: 3})
    b, _, h, w = depth.shape
    pix = pixel_grid(h, w, depth.device, depth.dtype).view(1, 3, h * w)
    rays = K_inv.to(depth.dtype) @ pix  # (B, 3, HW)
    return (rays * depth.view(b, 1, h * w)).view(b, 3, h, w)


def project(points: torch.Tensor, K: torch.Tensor, T: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """Project camera points through ``K @ [R | t]``.

    Args:
        points: (B, 3, H, W) points in the source camera frame.
        K: (B, 3, 3) intrinsics of the destination camera.
        T: (B, 3, 4) source -> destination transform, or None for identity.

    Returns:
        pixel coordinates (B, H, W, 2) as (u, v) in the destination image, and
        z (B, 1, H, W), the depth of the points in the destination camera. Pixels
        are divided by ``max(z, 1e-3)``; test ``z > 1e-3`` for validity.
    """
    check_shape("points", points, "(B, 3, H, W)", 4, {1: 3})
    b, _, h, w = points.shape
    check_shape("K", K, "(B, 3, 3)", 3, {0: b, 1: 3, 2: 3})
    flat = points.reshape(b, 3, h * w)
    if T is not None:
        check_shape("T", T, "(B, 3, 4)", 3, {0: b, 1: 3, 2: 4})
        T = T.to(points.dtype)
        flat = T[:, :, :3] @ flat + T[:, :, 3:]
    cam = K.to(points.dtype) @ flat
    z = cam[:, 2:3]
    uv = cam[:, :2] / z.clamp(min=Z_EPS)
    return uv.permute(0, 2, 1).reshape(b, h, w, 2), z.reshape(b, 1, h, w)


BOUNDS_TOL = 1e-3  # pixels: absorbs float round-off of K @ K^-1 at the image border


def in_bounds(pixel_coords: torch.Tensor, h: int, w: int) -> torch.Tensor:
    """(B, H', W', 2) pixel coordinates -> (B, 1, H', W') bool, inside [0, W-1] x [0, H-1] (+- 1e-3 px)."""
    u, v = pixel_coords[..., 0], pixel_coords[..., 1]
    t = BOUNDS_TOL
    return ((u >= -t) & (u <= w - 1 + t) & (v >= -t) & (v <= h - 1 + t)).unsqueeze(1)


def normalised_grid(pixel_coords: torch.Tensor, h: int, w: int, dtype: torch.dtype) -> torch.Tensor:
    """(B, H', W', 2) pixel coordinates (u, v) -> grid_sample's [-1, 1] coordinates for an
    (h, w) image with ``align_corners=True``: ``x = 2 u / (w - 1) - 1``."""
    scale = torch.tensor([2.0 / max(w - 1, 1), 2.0 / max(h - 1, 1)], device=pixel_coords.device, dtype=dtype)
    return pixel_coords.to(dtype) * scale - 1.0


def sample(img: torch.Tensor, pixel_coords: torch.Tensor, padding_mode: str = "border", grid: str = "aligned",
           zeros_outside: str = "bilinear") -> torch.Tensor:
    """Bilinearly sample ``img`` at pixel coordinates (integer pixel centres).

    Args:
        img: (B, C, H, W).
        pixel_coords: (B, H', W', 2) as (u, v) in ``img``'s pixels.
        padding_mode: "border" or "zeros" for samples outside the image.
        grid: "aligned" samples at exactly (u, v); "half_pixel" normalises (u, v) for
            ``align_corners=True`` but samples with ``align_corners=False`` (the released
            code), i.e. at ``(u, v) * (W / (W - 1), H / (H - 1)) - 0.5`` px.
        zeros_outside: with zeros padding, "exact" moves each out-of-range normalised
            coordinate to 2, so its sample is exactly 0 (released); "bilinear" leaves
            it to grid_sample, which mixes a sample straddling the border with 0.

    Returns:
        (B, C, H', W').
    """
    check_shape("img", img, "(B, C, H, W)", 4)
    check_shape("pixel_coords", pixel_coords, "(B, H', W', 2)", 4, {0: img.shape[0], 3: 2})
    h, w = img.shape[-2:]
    return sample_normalised(img, normalised_grid(pixel_coords, h, w, img.dtype), padding_mode, grid, zeros_outside)


def sample_normalised(img: torch.Tensor, g: torch.Tensor, padding_mode: str = "border", grid: str = "aligned",
                      zeros_outside: str = "bilinear") -> torch.Tensor:
    """:func:`sample` at grid_sample's [-1, 1] coordinates ``g`` (B, H', W', 2) (normalised for
    ``align_corners=True``, as :func:`normalised_grid` makes them)."""
    _check_padding(padding_mode)
    if grid not in GRIDS:
        raise InvalidValueError(f"grid must be one of {GRIDS}, got {grid!r}")
    if padding_mode == "zeros" and zeros_outside == "exact":
        g = torch.where((g > 1) | (g < -1), torch.full_like(g, 2.0), g)
    return F.grid_sample(img, g, mode="bilinear", padding_mode=padding_mode, align_corners=grid == "aligned")


def _reproject(depth: torch.Tensor, pose: torch.Tensor, K: torch.Tensor,
               in_image: str = "tolerant") -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Target pixels -> (coords (B, H, W, 2), z (B, 1, H, W), valid (B, 1, H, W)) in the reference view.

    ``in_image="tolerant"``: coords are pixel coordinates (u, v); valid = inside the
    image up to 1e-3 px and z > 1e-3.
    ``"strict"``: the released projection, float operation for float operation
    (``K [R | t]`` as one matrix, ``x = 2 (X / Z) / (W - 1) - 1`` with Z clamped at
    1e-3); coords are those normalised coordinates; valid = inside [-1, 1], no z
    test; z returned clamped. :func:`_sample_at` samples either.
    """
    check_shape("depth", depth, "(B, 1, H, W)", 4, {1: 1})
    b, _, h, w = depth.shape
    check_shape("pose", pose, f"(B, 6) with B = {b}", 2, {0: b, 1: 6})
    check_shape("K", K, f"(B, 3, 3) with B = {b}", 3, {0: b, 1: 3, 2: 3})
    if in_image not in IN_IMAGE:
        raise InvalidValueError(f"in_image must be one of {IN_IMAGE}, got {in_image!r}")
    K = K.to(depth.dtype)
    points = backproject(depth, torch.linalg.inv(K))
    T = pose_vec2mat(pose.to(depth.dtype))
    if in_image == "strict":
        P = K @ T
        cam = P[:, :, :3] @ points.reshape(b, 3, h * w) + P[:, :, 3:]
        z = cam[:, 2].clamp(min=Z_EPS)
        g = torch.stack([2 * (cam[:, 0] / z) / (w - 1) - 1, 2 * (cam[:, 1] / z) / (h - 1) - 1], 2).reshape(b, h, w, 2)
        return g, z.reshape(b, 1, h, w), (g.abs().amax(-1) <= 1).unsqueeze(1)
    pixel_coords, z = project(points, K, T)
    valid = in_bounds(pixel_coords, h, w) & (z > Z_EPS)
    return pixel_coords, z, valid


def _sample_at(img: torch.Tensor, coords: torch.Tensor, in_image: str, **how) -> torch.Tensor:
    """:func:`sample` at :func:`_reproject`'s coordinates (pixels, or normalised with ``strict``).
    Each call normalises pixel coordinates anew, so the gradients of the image and depth samples
    reach the coordinates apart (their sum keeps the order of additions it has always had)."""
    if in_image == "strict":
        return sample_normalised(img, coords, **how)
    return sample(img, coords, **how)


def inverse_warp(
    img: torch.Tensor,
    depth: torch.Tensor,
    pose: torch.Tensor,
    K: torch.Tensor,
    padding_mode: str = "border",
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Synthesize the target view by sampling the reference image.

    Args:
        img: (B, C, H, W) reference image.
        depth: (B, 1, H, W) target depth.
        pose: (B, 6) target -> reference vector (``p_ref = R p_tgt + t``).
        K: (B, 3, 3) intrinsics (shared by both views).
        padding_mode: "border" or "zeros".

    Returns:
        projected_img (B, C, H, W), valid_mask (B, 1, H, W) bool (projection
        inside [0, W-1] x [0, H-1] (+- 1e-3 px) of the reference image and z > 1e-3), and
        projected_depth (B, 1, H, W): z of the target points in the reference camera.
    """
    check_shape("depth", depth, "(B, 1, H, W)", 4, {1: 1})
    b, _, h, w = depth.shape
    check_shape("img", img, f"(B, C, {h}, {w}) with B = {b}", 4, {0: b, 2: h, 3: w})
    _check_padding(padding_mode)
    pixel_coords, z, valid = _reproject(depth, pose, K)
    return sample(img, pixel_coords, padding_mode), valid, z


def inverse_warp_depth(
    img: torch.Tensor,
    depth: torch.Tensor,
    ref_depth: torch.Tensor,
    pose: torch.Tensor,
    K: torch.Tensor,
    padding_mode: str = "border",
    *,
    grid: str = "aligned",
    in_image: str = "tolerant",
    zeros_outside: str = "bilinear",
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """:func:`inverse_warp` that also samples the reference's own depth (SC-SfMLearner's ``inverse_warp2``).

    Args:
        img: (B, C, H, W) reference image.
        depth: (B, 1, H, W) target depth.
        ref_depth: (B, 1, H, W) depth computed for the reference view.
        pose: (B, 6) target -> reference vector.
        K: (B, 3, 3) intrinsics.
        padding_mode: "border" or "zeros".
        grid, zeros_outside: as :func:`sample`; in_image: as :func:`_reproject`
            ("tolerant" or the released "strict").

    Returns:
        projected_img (B, C, H, W), valid_mask (B, 1, H, W) bool,
        projected_depth (B, 1, H, W) (z of the target points in the reference
        camera) and sampled_ref_depth (B, 1, H, W) (``ref_depth`` bilinearly
        sampled where the target pixels land).
    """
    check_shape("depth", depth, "(B, 1, H, W)", 4, {1: 1})
    b, _, h, w = depth.shape
    check_shape("img", img, f"(B, C, {h}, {w}) with B = {b}", 4, {0: b, 2: h, 3: w})
    check_shape("ref_depth", ref_depth, f"(B, 1, {h}, {w}) with B = {b}", 4, {0: b, 1: 1, 2: h, 3: w})
    _check_padding(padding_mode)
    coords, z, valid = _reproject(depth, pose, K, in_image)
    how = dict(padding_mode=padding_mode, grid=grid, zeros_outside=zeros_outside)
    return _sample_at(img, coords, in_image, **how), valid, z, _sample_at(ref_depth, coords, in_image, **how)
