"""Synthetic frames of the circle-grid board as a flange camera sees it.

Each dot's pixel coverage is exact up to 1/64 px² (edge pixels supersampled, rays traced to
the board plane, so perspective, tilt and distortion are honoured); then defocus blur that
grows away from the focus distance, uneven light (a gradient and the ring-light falloff),
printed-paper texture, noise, the camera response, the bit depth and JPEG compression. Marks
(`Mark`) add what a shop floor adds: dust, bites out of a rim, glare, clutter that is no dot.
"""

from __future__ import annotations

from typing import NamedTuple

import cv2
import numpy as np

from mgtui.core.camera import CameraModel


class Look(NamedTuple):
    """How the scene and the sensor look; defaults are a good, linear machine-vision set-up."""

    background: float = 205 / 255
    """Board white as a fraction of full scale."""
    dot: float = 35 / 255
    blur_px: float = 1.2
    """Optical blur σ at the focus distance."""
    defocus_px_per_mm: float = 0.5
    """Extra blur σ per mm away from the focus distance."""
    noise: float = 0.015
    """Gaussian noise σ as a fraction of full scale."""
    gradient: float = 0.10
    """Light falling off linearly by this fraction across the image (toward `gradient_deg`)."""
    gradient_deg: float = 30.0
    falloff: float = 0.15
    """Ring-light falloff: the corners this much darker than the centre (∝ r²)."""
    gamma: float = 1.0
    """Camera response: output = input^(1/gamma); 1 is linear."""
    bits: int = 8
    texture: float = 0.0
    """Printed-paper texture: the board's reflectance varies by this fraction (σ), in specks of a few px."""
    jpeg_quality: int = 0
    """JPEG-compress the 8-bit frame at this quality (0: not compressed)."""


class Mark(NamedTuple):
    """Something in view besides the board's dots, in image coordinates (pixels).

    `disc`, `polygon` (`sides`, turned `angle_deg`) and `plus` (arms `size_px` long, a fifth of
    that thick) are dark marks of darkness `level` (1: as dark as a dot); `bite` takes a disc out
    of whatever is dark there (a chipped print); `glare` adds `level` of full scale as a soft
    spot of radius `size_px` (a reflection of the light)."""

    kind: str
    centre_px: tuple[float, float]
    size_px: float
    level: float = 1.0
    sides: int = 0
    angle_deg: float = 0.0


class DotTruth(NamedTuple):
    """What the renderer drew for one dot (for benches and tests)."""

    col: int
    row: int
    centre_px: tuple[float, float]
    """Projection of the dot centre."""
    radius_px: float
    """Mean projected radius."""
    distance_mm: float
    """Along the optical axis, projection centre to the dot centre."""
    image_centre_px: tuple[float, float]
    """Centroid of the dot's image (the ellipse's centre when the board is viewed at a slant);
    off the projected centre by about r² tan(slant) / f."""
    image_radius_px: float
    """√(area / π) of the dot's image (at a slant, the ellipse's √(ab), not `radius_px`)."""


class Dot(NamedTuple):
    """A dot on the board plane, in the camera frame."""

    col: int
    row: int
    centre_cam_mm: np.ndarray
    radius_mm: float


SUPERSAMPLE = 8


def render(camera: CameraModel, dots: list[Dot], plane_normal_cam: np.ndarray, look: Look,
           rng: np.random.Generator, marks: tuple[Mark, ...] = ()) -> tuple[np.ndarray, list[DotTruth]]:
    """An image (uint8 for 8 bits, uint16 above) and the truth of every dot drawn into it."""
    H, W = camera.height_px, camera.width_px
    dark = np.zeros((H, W), dtype=np.float32)
    truths = []
    n = np.asarray(plane_normal_cam, dtype=float)
    for dot in dots:
        truth = _draw_dot(camera, dot, n, look, dark)
        if truth is not None:
            truths.append(truth)
    glare = np.zeros((H, W), dtype=np.float32)
    for mark in marks:
        _draw_mark(mark, dark, glare, look.blur_px)
    np.maximum(dark, 0.0, out=dark)                              # a mark may be darker than a dot
    light = _light_field(camera, look)
    paper = np.float32(look.background)
    if look.texture > 0:
        specks = cv2.GaussianBlur(rng.standard_normal((H, W), dtype=np.float32), (0, 0), 1.5)
        paper = paper * (1.0 + specks * np.float32(look.texture / max(float(specks.std()), 1e-6)))
    img = light * (paper - (paper - np.float32(look.dot)) * dark) + glare
    img += rng.standard_normal((H, W), dtype=np.float32) * np.float32(look.noise)
    np.clip(img, 0.0, 1.0, out=img)
    if look.gamma != 1.0:
        img = img ** np.float32(1.0 / look.gamma)
    full = (1 << look.bits) - 1
    out = np.rint(img * full).astype(np.uint8 if look.bits <= 8 else np.uint16)
    if look.jpeg_quality and look.bits <= 8:
        ok, buf = cv2.imencode(".jpg", out, [cv2.IMWRITE_JPEG_QUALITY, int(look.jpeg_quality)])
        out = cv2.imdecode(buf, cv2.IMREAD_GRAYSCALE)
    return out, truths


def _draw_mark(mark: Mark, dark: np.ndarray, glare: np.ndarray, blur_px: float) -> None:
    H, W = dark.shape
    cu, cv = mark.centre_px
    reach = mark.size_px * (1.5 if mark.kind == "polygon" else 1.0) + 4 * blur_px + 4
    u0, u1 = int(max(0, np.floor(cu - reach))), int(min(W, np.ceil(cu + reach) + 1))
    v0, v1 = int(max(0, np.floor(cv - reach))), int(min(H, np.ceil(cv + reach) + 1))
    if u0 >= u1 or v0 >= v1:
        return
    k = 4
    offs = (np.arange(k) + 0.5) / k - 0.5
    vv, uu = np.mgrid[v0:v1, u0:u1].astype(np.float32)
    du, dv = np.meshgrid(offs, offs)
    x = uu[..., None] + du.ravel() - cu                              # supersampled, relative to the mark
    y = vv[..., None] + dv.ravel() - cv
    if mark.kind == "glare":
        spot = np.exp(-0.5 * (x[..., 0] ** 2 + y[..., 0] ** 2) / (mark.size_px / 2) ** 2)
        glare[v0:v1, u0:u1] += np.float32(mark.level) * spot.astype(np.float32)
        return
    a = np.radians(mark.angle_deg)
    xr, yr = np.cos(a) * x + np.sin(a) * y, -np.sin(a) * x + np.cos(a) * y
    if mark.kind in ("disc", "bite"):
        inside = xr ** 2 + yr ** 2 < mark.size_px ** 2
    elif mark.kind == "polygon":                                    # circumradius size_px
        theta = np.arctan2(yr, xr)
        sector = 2 * np.pi / mark.sides
        apothem = mark.size_px * np.cos(sector / 2)
        inside = np.hypot(xr, yr) * np.cos((theta % sector) - sector / 2) < apothem
    elif mark.kind == "plus":
        t = mark.size_px / 5
        inside = ((np.abs(xr) < mark.size_px) & (np.abs(yr) < t)) | ((np.abs(yr) < mark.size_px) & (np.abs(xr) < t))
    else:
        raise ValueError(f"no mark of kind {mark.kind!r}")
    cover = inside.mean(axis=-1).astype(np.float32)
    if blur_px > 0.05:
        cover = cv2.GaussianBlur(cover, (0, 0), blur_px, borderType=cv2.BORDER_CONSTANT)
    if mark.kind == "bite":
        dark[v0:v1, u0:u1] -= cover * dark[v0:v1, u0:u1]
    else:
        dark[v0:v1, u0:u1] += np.float32(mark.level) * cover


def _draw_dot(camera: CameraModel, dot: Dot, n: np.ndarray, look: Look, dark: np.ndarray) -> DotTruth | None:
    c = dot.centre_cam_mm
    if c[2] <= camera.focal_mm:
        return None
    centre_px = camera.project(c)[0]
    scale = camera.f_px / c[2]
    r_px = dot.radius_mm * scale
    sigma = float(np.hypot(look.blur_px, look.defocus_px_per_mm * (c[2] - camera.focus_distance_mm)))
    half = r_px * 1.15 + 4 * sigma + 4
    H, W = dark.shape
    u0, u1 = int(max(0, np.floor(centre_px[0] - half))), int(min(W, np.ceil(centre_px[0] + half) + 1))
    v0, v1 = int(max(0, np.floor(centre_px[1] - half))), int(min(H, np.ceil(centre_px[1] + half) + 1))
    if u0 >= u1 or v0 >= v1:
        return None
    vv, uu = np.mgrid[v0:v1, u0:u1]
    rho_px = _edge_distance_px(camera, np.column_stack([uu.ravel() + 0.0, vv.ravel() + 0.0]), dot, n, scale)
    cover = (rho_px < 0).astype(np.float32)
    edge = np.abs(rho_px) < 1.0
    if edge.any():
        k = SUPERSAMPLE
        offs = (np.arange(k) + 0.5) / k - 0.5
        du, dv = np.meshgrid(offs, offs)
        pts = np.column_stack([uu.ravel()[edge], vv.ravel()[edge]])
        sub = (pts[:, None, :] + np.stack([du.ravel(), dv.ravel()], 1)[None, :, :]).reshape(-1, 2)
        inside = _edge_distance_px(camera, sub, dot, n, scale) < 0
        cover[edge] = inside.reshape(-1, k * k).mean(axis=1)
    patch = cover.reshape(v1 - v0, u1 - u0)
    area = float(patch.sum())
    if area == 0:                                                 # its window only grazes the frame
        return None
    image_centre = (float((patch.sum(axis=0) @ np.arange(u0, u1)) / area),
                    float((patch.sum(axis=1) @ np.arange(v0, v1)) / area))
    if sigma > 0.05:
        patch = cv2.GaussianBlur(patch, (0, 0), sigma, borderType=cv2.BORDER_CONSTANT)
    dark[v0:v1, u0:u1] += patch
    return DotTruth(dot.col, dot.row, (float(centre_px[0]), float(centre_px[1])), float(r_px), float(c[2]),
                    image_centre, float(np.sqrt(area / np.pi)))


def _edge_distance_px(camera: CameraModel, uv: np.ndarray, dot: Dot, n: np.ndarray, scale: float) -> np.ndarray:
    """Signed distance, in pixels at the dot's scale, from each pixel's ray hit to the dot's rim."""
    rays = camera.rays(uv)
    t = (dot.centre_cam_mm @ n) / (rays @ n)
    hit = rays * t[:, None]
    return (np.linalg.norm(hit - dot.centre_cam_mm, axis=1) - dot.radius_mm) * scale


def _light_field(camera: CameraModel, look: Look) -> np.ndarray:
    H, W = camera.height_px, camera.width_px
    cx, cy = camera.centre_px
    u = (np.arange(W, dtype=np.float32) - cx) / W
    v = (np.arange(H, dtype=np.float32) - cy) / H
    a = np.radians(look.gradient_deg)
    ramp = 1.0 - look.gradient * (np.cos(a) * u[None, :] + np.sin(a) * v[:, None] + 0.5)
    r2 = (u[None, :] ** 2 + (v[:, None] * H / W) ** 2) / (0.25 + 0.25 * (H / W) ** 2)
    return (ramp * (1.0 - look.falloff * r2)).astype(np.float32)
