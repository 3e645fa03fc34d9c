"""Synthetic RGB-D scenes for recorded camera streams: a table, a printed ArUco marker at a known pose,
and a real hand photograph (../shared/fixtures/hands) moved along a known 3D path.

The hand is a rounded slab: its outline (the photograph's alpha) lies in a mid-plane through the fingertip
apex, which may be pitched (the finger pointing down toward the apex), and its surface rises to
`finger_radius_m` above that plane with a round profile from the outline inward, so the depth camera sees
the top of the finger, as a real one does, not the apex. The truth of every frame is the manually annotated
fingertip apex of the photograph (hands.json), never a tracker's landmark. Depth agrees with the geometry
(table plane, hand surface) with D415-like noise, edge dropouts and holes. Scenes vary what a cell varies:
camera height and tilt, table colour and texture, lighting, hand size, left or right hand (the crop
mirrored), finger pitch.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from shared import poses
from shared.camera.geometry import Intrinsics
from shared.poses import pose

FIXTURES_ENV = "NOCODE_FIXTURES"


class FixturesMissing(RuntimeError):
    pass


def fixtures_dir() -> Path:
    from shared.config import REPO_ROOT

    return Path(os.environ.get(FIXTURES_ENV, REPO_ROOT.parent / "shared" / "fixtures"))


@dataclass(frozen=True)
class HandCrop:
    name: str
    rgba: np.ndarray  # H x W x 4, RGB order
    tip_px: tuple[float, float]  # annotated apex of the index fingertip, crop pixels

    def mirrored(self) -> HandCrop:
        """The other hand: the photograph flipped left to right."""
        w = self.rgba.shape[1]
        return HandCrop(f"{self.name}_mirrored", np.ascontiguousarray(self.rgba[:, ::-1]),
                        (w - 1 - self.tip_px[0], self.tip_px[1]))

    @classmethod
    def load_all(cls, folder: Path | None = None) -> list[HandCrop]:
        folder = (folder or fixtures_dir()) / "hands"
        index = folder / "hands.json"
        if not index.exists():
            raise FixturesMissing(f"hand fixtures not found at {folder} (set ${FIXTURES_ENV})")
        crops = []
        for entry in json.loads(index.read_text())["hands"]:
            bgra = cv2.imread(str(folder / entry["file"]), cv2.IMREAD_UNCHANGED)
            crops.append(cls(entry["file"].removesuffix(".png"), cv2.cvtColor(bgra, cv2.COLOR_BGRA2RGBA),
                              tuple(float(v) for v in entry["index_tip_px"])))
        return crops


@dataclass(frozen=True)
class CameraModel:
    """A D415 as streamed: colour 848x480 (69° wide: fx 615 px), depth 848x480 (65°: fx 665 px), the depth
    origin 15 mm beside the colour one."""

    color: Intrinsics = Intrinsics(848, 480, 615.0, 615.0, 424.0, 240.0)
    depth: Intrinsics = Intrinsics(848, 480, 665.0, 665.0, 424.0, 240.0)
    X_color_depth: np.ndarray = field(default_factory=lambda: pose([-0.015, 0.0, 0.0]))
    depth_units_m: float = 0.001
    fps: int = 30


def overhead_camera(height_m: float = 0.72, tilt_rad: float = 0.14, offset=(0.02, -0.22)) -> np.ndarray:
    """X_target_color of a camera above the table looking down, tilted toward the marker."""
    look_down = pose([offset[0], offset[1], height_m], [np.pi, 0.0, 0.0])  # camera z = -table z
    return look_down @ pose([0, 0, 0], [tilt_rad, 0.0, 0.0])


@dataclass(frozen=True)
class MarkerSpec:
    dictionary: str = "DICT_4X4_50"
    marker_id: int = 0
    size_m: float = 0.10
    sheet_m: float = 0.14  # white paper around the marker


@dataclass(frozen=True)
class HandPose:
    p_target: np.ndarray  # fingertip apex in the target frame (m)
    yaw_rad: float = 0.0  # finger direction: target +y turned by yaw about +z
    pitch_rad: float = 0.0  # the finger pointing down toward the apex by this much (the hand behind it higher)


@dataclass(frozen=True)
class FrameSpec:
    hand: HandPose | None
    marker_visible: bool = True
    label: str = ""


@dataclass
class Scene:
    camera: CameraModel
    X_target_color: np.ndarray
    marker: MarkerSpec
    hand: HandCrop
    hand_length_m: float = 0.21  # physical height of the crop
    seed: int = 0
    table_rgb: tuple[int, int, int] = (92, 96, 100)
    table_texture: float = 4.0  # σ of the table's smooth colour variation (grey levels)
    table_grain: float = 0.0  # amplitude of a wood-like stripe pattern (grey levels)
    light_gain: float = 1.0  # overall brightness
    light_gradient: float = 0.0  # brightness change from one side of the image to the other (fraction)
    finger_radius_m: float = 0.008  # half the finger's thickness: how far its top is above the apex

    def __post_init__(self):
        self.rng = np.random.default_rng(self.seed)
        self.X_color_target = poses.inverse(self.X_target_color)
        self.X_depth_target = poses.inverse(self.camera.X_color_depth) @ self.X_color_target
        self._light = self._lighting()
        self._background = np.clip(self._render_background() * self._light, 0, 255).astype(np.uint8)
        self._table_depth = self._plane_depth(np.zeros(3), np.array([0.0, 0.0, 1.0]))
        self._relief = self._hand_relief()

    # ---- static parts ---------------------------------------------------------------------------------

    def _homography(self, K: np.ndarray, X_cam_target: np.ndarray, origin, ex, ey) -> np.ndarray:
        R = X_cam_target[:3, :3]
        t = X_cam_target[:3, 3]
        return K @ np.column_stack([R @ ex, R @ ey, R @ origin + t])

    def _render_background(self) -> np.ndarray:
        c = self.camera.color
        img = np.empty((c.height, c.width, 3), np.uint8)
        img[:] = self.table_rgb
        # a faint, smooth texture so the table is not a flat colour
        low = cv2.resize(self.rng.normal(0, self.table_texture, (c.height // 40, c.width // 40)),
                         (c.width, c.height), interpolation=cv2.INTER_CUBIC)
        if self.table_grain:
            x = np.arange(c.width)[None, :] + 8 * np.sin(np.arange(c.height)[:, None] / 37.0)
            low = low + self.table_grain * np.sin(x / 5.3) * np.sin(x / 23.0)
        img = np.clip(img + low[..., None], 0, 255).astype(np.uint8)
        sheet = self._sheet_texture()
        s = self.marker.sheet_m / sheet.shape[0]
        half = self.marker.sheet_m / 2
        H = self._homography(c.K, self.X_color_target, np.array([-half + s / 2, half - s / 2, 0.0]),
                             np.array([s, 0, 0]), np.array([0, -s, 0]))
        warped = cv2.warpPerspective(sheet, H, (c.width, c.height), flags=cv2.INTER_LINEAR, borderValue=0)
        mask = cv2.warpPerspective(np.full(sheet.shape[:2], 255, np.uint8), H, (c.width, c.height),
                                   flags=cv2.INTER_LINEAR)[..., None] / 255.0
        return (img * (1 - mask) + cv2.cvtColor(warped, cv2.COLOR_GRAY2RGB) * mask).astype(np.uint8)

    def _sheet_texture(self, px_per_m: int = 4000) -> np.ndarray:
        dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.marker.dictionary))
        marker_px = round(self.marker.size_m * px_per_m)
        sheet_px = round(self.marker.sheet_m * px_per_m)
        sheet = np.full((sheet_px, sheet_px), 235, np.uint8)
        marker = cv2.aruco.generateImageMarker(dictionary, self.marker.marker_id, marker_px)
        o = (sheet_px - marker_px) // 2
        sheet[o:o + marker_px, o:o + marker_px] = np.where(marker > 127, 235, 20)
        return sheet

    def _lighting(self) -> np.ndarray:
        """Per-pixel brightness factor of the colour image."""
        c = self.camera.color
        ramp = np.linspace(-0.5, 0.5, c.width)[None, :, None]
        return np.broadcast_to(self.light_gain * (1 + self.light_gradient * ramp), (c.height, c.width, 1))

    def _hand_relief(self) -> np.ndarray:
        """Height of the hand's surface above its mid-plane per crop pixel (m): a round profile rising from
        the outline to finger_radius_m within that distance of it."""
        s = self.hand_length_m / self.hand.rgba.shape[0]
        inside = (self.hand.rgba[..., 3] > 127).astype(np.uint8)
        dist_m = cv2.distanceTransform(inside, cv2.DIST_L2, 5) * s
        r = self.finger_radius_m
        return np.sqrt(np.clip(1 - (1 - np.minimum(dist_m, r) / r) ** 2, 0, 1)).astype(np.float32) * r

    def _plane_depth(self, p_plane: np.ndarray, n_plane: np.ndarray, region=None) -> np.ndarray:
        """Depth (m, along the depth camera's axis) at every depth pixel of the plane through p_plane with
        normal n_plane (both in the target frame)."""
        d = self.camera.depth
        x0, y0, x1, y1 = region or (0, 0, d.width, d.height)
        u, v = np.meshgrid(np.arange(x0, x1), np.arange(y0, y1))
        rays = np.stack([(u - d.cx) / d.fx, (v - d.cy) / d.fy, np.ones_like(u, float)], axis=-1)
        n_depth = self.X_depth_target[:3, :3] @ n_plane
        return float(n_depth @ poses.apply(self.X_depth_target, p_plane)) / (rays @ n_depth)

    # ---- per frame ------------------------------------------------------------------------------------

    def hand_plane(self, hand: HandPose):
        """Origin and axes (target frame, per crop pixel) of the hand's mid-plane."""
        s = self.hand_length_m / self.hand.rgba.shape[0]
        up = self.finger_direction(hand)
        right = np.array([np.cos(hand.yaw_rad), np.sin(hand.yaw_rad), 0.0])
        tu, tv = self.hand.tip_px
        origin = np.asarray(hand.p_target, float) - tu * s * right + tv * s * up
        return origin, s * right, -s * up

    def _warp_roi(self, image: np.ndarray, H: np.ndarray, size: tuple[int, int]):
        h, w = image.shape[:2]
        corners = cv2.perspectiveTransform(np.array([[[0, 0], [w, 0], [w, h], [0, h]]], np.float32), H)[0]
        x0, y0 = np.maximum(np.floor(corners.min(0)).astype(int) - 2, 0)
        x1, y1 = np.minimum(np.ceil(corners.max(0)).astype(int) + 2, size)
        if x1 <= x0 or y1 <= y0:
            return None
        shift = np.array([[1, 0, -x0], [0, 1, -y0], [0, 0, 1.0]])
        warped = cv2.warpPerspective(image, shift @ H, (int(x1 - x0), int(y1 - y0)), flags=cv2.INTER_AREA)
        return (int(x0), int(y0), int(x1), int(y1)), warped

    def render(self, spec: FrameSpec) -> tuple[np.ndarray, np.ndarray]:
        """(colour RGB uint8, depth z16 in depth units) of one frame."""
        cam = self.camera
        color = self._background.copy()
        depth_m = self._table_depth.copy()
        if not spec.marker_visible:
            self._cover_marker(color)
        if spec.hand is not None:
            origin, ex, ey = self.hand_plane(spec.hand)
            normal = np.cross(ex, ey)
            normal *= np.sign(normal[2]) / np.linalg.norm(normal)  # up, away from the table
            H = self._homography(cam.color.K, self.X_color_target, origin, ex, ey)
            placed = self._warp_roi(self.hand.rgba, H, (cam.color.width, cam.color.height))
            if placed:
                (x0, y0, x1, y1), rgba = placed
                a = rgba[..., 3:4] / 255.0
                lit = rgba[..., :3] * self._light[y0:y1, x0:x1]
                blended = color[y0:y1, x0:x1] * (1 - a) + lit * a
                # sensor noise where it matters (the hand); a noisy full frame would not compress in the file
                noise = self.rng.standard_normal(blended.shape, dtype=np.float32) * 1.5
                color[y0:y1, x0:x1] = np.clip(blended + noise, 0, 255).astype(np.uint8)
            Hd = self._homography(cam.depth.K, self.X_depth_target, origin, ex, ey)
            layers = np.dstack([self.hand.rgba[..., 3].astype(np.float32) / 255.0, self._relief])
            placed = self._warp_roi(layers, Hd, (cam.depth.width, cam.depth.height))
            if placed:
                (x0, y0, x1, y1), warped = placed
                alpha, relief = warped[..., 0], warped[..., 1]
                # the surface the relief above the mid-plane along each pixel's ray, as on a round finger seen
                # through its axis
                d = cam.depth
                u, v = np.meshgrid((np.arange(x0, x1) - d.cx) / d.fx, (np.arange(y0, y1) - d.cy) / d.fy)
                hand_depth = self._plane_depth(np.asarray(spec.hand.p_target, float), normal,
                                               (x0, y0, x1, y1)) - relief / np.sqrt(1 + u**2 + v**2)
                region = depth_m[y0:y1, x0:x1]
                region[alpha > 0.5] = hand_depth[alpha > 0.5]
                # stereo depth fails at the hand's silhouette
                edge = (alpha > 0.05) & (alpha < 0.95) & (self.rng.random(alpha.shape) < 0.7)
                region[edge] = 0.0
        return color, self._depth_sensor(depth_m)

    def _cover_marker(self, color: np.ndarray) -> None:
        """Something (a sheet of paper) lies over the marker."""
        half = self.marker.sheet_m / 2 + 0.01
        corners = np.array([[-half, half, 0.002], [half, half, 0.002], [half, -half, 0.002], [-half, -half, 0.002]])
        px = self.camera.color.project(poses.apply(self.X_color_target, corners))
        cv2.fillConvexPoly(color, px.astype(np.int32), (180, 170, 150))

    def _depth_sensor(self, depth_m: np.ndarray) -> np.ndarray:
        """D415-like: noise growing with Z² (0.08 px subpixel, 55 mm baseline), correlated over the stereo
        matching window (~4 px), holes, mm quantisation."""
        valid = depth_m > 0
        sigma = depth_m**2 * 0.08 / (self.camera.depth.fx * 0.055)
        h, w = depth_m.shape
        coarse = self.rng.standard_normal((h // 4 + 1, w // 4 + 1), dtype=np.float32) * 1.6  # unit σ after blur
        unit = cv2.resize(coarse, (w + 4, h + 4), interpolation=cv2.INTER_LINEAR)[2:h + 2, 2:w + 2]
        noisy = depth_m + unit * sigma
        noisy[~valid | (self.rng.random(depth_m.shape) < 0.005)] = 0.0
        return np.clip(np.round(noisy / self.camera.depth_units_m), 0, 65535).astype(np.uint16)

    def finger_direction(self, hand: HandPose) -> np.ndarray:
        """Knuckle → apex, in the target frame."""
        c = np.cos(hand.pitch_rad)
        return np.array([-np.sin(hand.yaw_rad) * c, np.cos(hand.yaw_rad) * c, -np.sin(hand.pitch_rad)])
