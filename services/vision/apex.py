"""The fingertip modelled instead of a landmark offset. MediaPipe's landmark 8 sits inside the fingertip, some
millimetres behind the apex, and the depth camera sees the top of the finger, a finger's half-thickness above
the apex; both change with the viewing angle, so no single offset holds over the table.

- The apex pixel: along the finger (landmark 7 → 8), where the colour changes from finger to background,
  next to where the depth says the finger ends.
- The apex point: the finger's top surface is a line (fitted to the depth along the finger, so a finger
  pitched toward the table is followed); the finger's axis runs `radius` below it, and the apex is where
  the apex pixel's ray meets that axis.
Units: pixels in the colour image, metres in the camera frame."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import cv2
import numpy as np

from shared.camera.depth import surface_depth
from shared.camera.geometry import Intrinsics
from shared.camera.source import Frame

STEP_PX = 0.5


@dataclass(frozen=True)
class Apex:
    p_camera: np.ndarray  # the apex of the fingertip
    direction_camera: np.ndarray  # along the finger, toward the apex (unit)


class ApexOffsets:
    """Where the apex lies along the finger, beyond landmark 8 in landmark 7-8 lengths: the median of the last
    `frames` measured. The offset is the finger's shape, which moves with the landmarks, so the median does
    not lag a moving finger. It outvotes a frame whose depth ends a few pixels off (the depth's noise at a
    small fingertip) and that took another edge for the tip: the marker's beyond a strip of table, or a
    paler fingertip's (in a third to half of the frames of some held takes, whose jitter reached 2.4 mm)."""

    def __init__(self, frames: int, default: float):
        self.recent: deque[float] = deque(maxlen=frames)
        self.default = default

    def update(self, measured: float | None) -> float:
        """This frame's offset (None: no colour edge found) in, the one to use out."""
        if measured is not None:
            self.recent.append(measured)
        return float(np.median(self.recent)) if self.recent else self.default

    def reset(self) -> None:
        self.recent.clear()


def apex_pixel(color: np.ndarray, tip: np.ndarray, dip: np.ndarray, min_contrast: float,
               depth_end: float | None = None) -> np.ndarray | None:
    """Where the colour along the ray dip → tip → beyond changes from the finger's to the background's
    (halfway between the two, to a fraction of a pixel); None without enough contrast. `depth_end` (pixels
    from dip along the ray) is where the depth says the finger ends: the colours either side of it are the
    ones compared, so an edge beyond (the marker beside a fingertip on its sheet) is not taken for the tip."""
    length = float(np.linalg.norm(tip - dip))
    if length < 2.0:
        return None
    u = (tip - dip) / length
    n = np.array([-u[1], u[0]])
    s = np.arange(0.3 * length, 2.2 * length, STEP_PX)
    across = np.array([-1.5, 0.0, 1.5])
    pts = dip + s[:, None, None] * u + across[None, :, None] * n  # len(s) x 3 x 2
    samples = cv2.remap(color, pts[..., 0].astype(np.float32), pts[..., 1].astype(np.float32), cv2.INTER_LINEAR,
                        borderMode=cv2.BORDER_REPLICATE).astype(np.float32).mean(axis=1)
    edge = None
    if depth_end is not None:
        edge = _local_crossing(samples, s, depth_end, min_contrast, reach=6.0)
    if edge is None:
        finger = np.median(samples[s <= 0.8 * length], axis=0)
        background = np.median(samples[s >= 1.7 * length], axis=0)
        if np.linalg.norm(finger - background) < min_contrast:
            return None
        edge = _crossing(samples, s, finger, background, 0.6 * length)
        if edge is None:
            return None
    # again with the colours right on either side of that edge: a fingertip paler than the finger, or another
    # background there than farther on, moves it no more
    edge = _local_crossing(samples, s, edge, min_contrast, reach=4.0) or edge
    return dip + edge * u


def _local_crossing(samples: np.ndarray, s: np.ndarray, near: float, min_contrast: float,
                    reach: float) -> float | None:
    """The finger/background crossing within `reach` pixels of `near`, judged by the colours 2-5 px before and
    after `near`; None without enough samples or contrast there."""
    off = s - near
    before = samples[(off <= -2) & (off >= -5)]
    after = samples[(off >= 2) & (off <= 5)]
    if len(before) < 3 or len(after) < 3:
        return None
    finger = np.median(before, axis=0)
    # each colour seen after it that differs from the finger's, not their median: a fingertip on the marker's
    # white sheet 2-3 px before its black border has two, and measured from a mix of both the sheet looked
    # like finger (the apex went to the border, 5 mm on)
    contrast = np.linalg.norm(after - finger, axis=1)
    backgrounds = after[contrast >= min_contrast]
    if len(backgrounds) == 0:
        return None
    edge = _crossing(samples, s, finger, backgrounds, near - reach)
    return edge if edge is not None and abs(edge - near) <= reach else None


def _depth_at(frame: Frame, px: np.ndarray) -> np.ndarray:
    """Depth (m) at each of the pixels px (N x 2, nearest pixel); 0 where there is none or outside the image."""
    ij = np.rint(px).astype(int)
    h, w = frame.depth.shape
    ok = (ij[:, 0] >= 0) & (ij[:, 0] < w) & (ij[:, 1] >= 0) & (ij[:, 1] < h)
    z = np.zeros(len(px))
    z[ok] = frame.depth[ij[ok, 1], ij[ok, 0]] * frame.depth_scale
    return z


def depth_end(frame: Frame, tip: np.ndarray, dip: np.ndarray, step_m: float = 0.006) -> float | None:
    """How far from dip along dip → tip the depth leaves the finger: the first pixel past 0.6 of the way to
    the tip that is `step_m` farther than the finger's top near the tip (or has no depth); None if it never
    does within twice that length."""
    length = float(np.linalg.norm(tip - dip))
    u = (tip - dip) / length
    s = np.arange(0.4 * length, 2.2 * length, 1.0)
    z = _depth_at(frame, dip + s[:, None] * u)
    on_finger = z[(s <= 0.9 * length) & (z > 0)]
    if on_finger.size < 2:
        return None
    top = float(np.median(on_finger))
    beyond = np.nonzero((s >= 0.6 * length) & ((z == 0) | (z > top + step_m)))[0]
    return float(s[beyond[0]]) - 0.5 if beyond.size else None


def _crossing(samples: np.ndarray, s: np.ndarray, finger: np.ndarray, background: np.ndarray,
              start: float) -> float | None:
    """The first position from `start` on where the colour is nearer a background colour (one, or a row of
    them: the nearest counts) than the finger: a distance from the background (1 on the finger, 0 on the
    background), not a projection on finger - background, so that a nail of another colour than the skin
    still counts as finger."""
    background = np.atleast_2d(background)
    scale = np.maximum(np.linalg.norm(finger - background, axis=1), 1e-6)
    fingerness = (np.linalg.norm(samples[:, None] - background[None], axis=2) / scale).min(axis=1)
    first = int(np.searchsorted(s, start))
    below = np.nonzero(fingerness[first:] < 0.5)[0]
    if below.size == 0 or first + below[0] == 0:
        return None
    i = first + int(below[0])
    a, b = fingerness[i - 1], fingerness[i]
    return float(s[i - 1] + STEP_PX * (a - 0.5) / max(a - b, 1e-6))


def _closest_on_ray(ray: np.ndarray, point: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """The point of the ray from the camera origin along `ray` closest to the line point + t * direction."""
    b = float(ray @ direction)
    denom = 1.0 - b * b
    if denom < 1e-6:  # the line runs along the ray: its nearest point to the origin
        return ray * float(ray @ point)
    d, e = float(ray @ point), float(direction @ point)
    return ray * ((d - b * e) / denom)


def _top_line(frame: Frame, intrinsics: Intrinsics, start: np.ndarray, end: np.ndarray, half_width: float):
    """The finger's top surface as a 3D line (a point, the unit direction toward `start`): the depth in a strip
    along the finger's middle from `start` (a radius behind the apex, where the round tip reaches its full
    height) to `end` (landmark 6: a long baseline, so depth noise hardly tilts the line), fitted robustly:
    pixels well beyond the line (the finger's round sides, the table, a hole filled from it) are left out,
    so a strip not quite on the finger's middle still gives its top. None with too little depth."""
    span = float(np.linalg.norm(end - start))
    if span < 3.0:
        return None
    u = (end - start) / span
    n = np.array([-u[1], u[0]])
    along, across = np.meshgrid(np.arange(0.0, span, 1.0), np.arange(-half_width, half_width + 1e-9, 1.0))
    px = start + along.reshape(-1, 1) * u + across.reshape(-1, 1) * n
    z = _depth_at(frame, px)
    keep = z > 0
    s, z = along.reshape(-1)[keep], z[keep]
    for _ in range(3):
        if len(s) < 8 or np.ptp(s) < 0.5 * span:
            return None
        coef = np.polyfit(s, z, 1)
        residual = z - np.polyval(coef, s)  # > 0: farther than the line, off the top (its round side, the table)
        inliers = (residual <= max(0.0015, 1.5 * residual.std())) & (residual >= -0.006)
        if inliers.all():
            break
        s, z = s[inliers], z[inliers]
    a = intrinsics.deproject(*start, float(np.polyval(coef, 0.0)))
    b = intrinsics.deproject(*end, float(np.polyval(coef, span)))
    return (a + b) / 2, (a - b) / np.linalg.norm(a - b)


def locate_apex(frame: Frame, intrinsics: Intrinsics, tip: np.ndarray, dip: np.ndarray, pip: np.ndarray,
                radius_m: float, offsets: ApexOffsets, min_contrast: float) -> Apex | None:
    """The apex of the index fingertip in the camera frame from landmarks 8 (tip), 7 (dip) and 6 (pip); None
    when the finger's depth cannot be read. `offsets`: the recent frames' apex offsets (this one's is added);
    without a colour edge or an earlier frame's, the apex is placed from the landmark."""
    length = float(np.linalg.norm(tip - dip))
    if length < 2.0:
        return None
    u = (tip - dip) / length
    edge_px = apex_pixel(frame.color, tip, dip, min_contrast, depth_end(frame, tip, dip))
    measured = None if edge_px is None else float((edge_px - tip) @ u) / length
    apex_px = tip + offsets.update(measured) * length * u
    x, y = np.rint(tip).astype(int)
    patch = frame.depth[max(y - 2, 0):y + 3, max(x - 2, 0):x + 3]
    if not np.any(patch):
        return None
    radius_px = radius_m * intrinsics.fx / (float(np.median(patch[patch > 0])) * frame.depth_scale)
    start = apex_px - radius_px * u
    line = _top_line(frame, intrinsics, start, pip, 0.5 * radius_px)
    z_start = surface_depth(frame, start, max(2.0, 0.6 * radius_px))
    if line is None or z_start is None:
        return None
    # the line's tilt from the whole strip; its height where it starts, from the nearest surface there (a
    # line's end is its noisiest point: 2 mm from frame to frame)
    direction = line[1]
    center = intrinsics.deproject(*start, z_start)
    ray = intrinsics.deproject(*apex_px, 1.0)
    ray /= np.linalg.norm(ray)
    # the axis: the top line moved by the radius away from the camera, square to the finger (the ray through a
    # round finger's axis meets its surface a radius before the axis)
    down = ray - (ray @ direction) * direction
    down /= np.linalg.norm(down)
    p_apex = _closest_on_ray(ray, center + radius_m * down, direction)
    return Apex(p_apex, direction)
