"""Hand trackers behind one small interface: MediaPipe's Tasks HandLandmarker, and its two models (palm
detector, landmarks) run on LiteRT the way its VIDEO mode runs them (the default)."""

from __future__ import annotations

import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import cv2
import numpy as np

from shared.camera.config import TrackingConfig
from shared.camera.hand_model import LANDMARK_MODELS, PALM_MODEL

INDEX_PIP, INDEX_DIP, INDEX_TIP = 6, 7, 8
PALM = (0, 5, 9, 13, 17)  # wrist and the finger bases: their mean is the palm centre


@dataclass(frozen=True)
class HandLandmarks:
    pixels: np.ndarray  # 21 x 2, colour image pixels
    score: float
    view: tuple[int, int, int, int] | None = None  # the image region (x0, y0, x1, y1) the tracker saw; None: all


def search_windows(region: tuple[int, ...], zoom: float) -> list[tuple[int, int, int, int]]:
    """Boxes `zoom` times the region's size in its four corners (overlapping for zoom > 1/2)."""
    x0, y0, x1, y1 = region
    return [window_around(np.array([x, y]), region, zoom) for y in (y0, y1) for x in (x0, x1)]


def window_around(center: np.ndarray, region: tuple[int, ...], zoom: float) -> tuple[int, int, int, int]:
    """The box `zoom` times the region's size, centred on `center` (px) as far as the region allows."""
    x0, y0, x1, y1 = region
    w, h = round(zoom * (x1 - x0)), round(zoom * (y1 - y0))
    left = int(np.clip(round(center[0] - w / 2), x0, x1 - w))
    top = int(np.clip(round(center[1] - h / 2), y0, y1 - h))
    return left, top, left + w, top + h


def region_of_interest(roi: tuple[float, float, float, float] | None, shape: tuple[int, ...]) -> tuple[int, ...]:
    """Pixel box (x0, y0, x1, y1) of `roi` (fractions of the image) in an image of `shape`; None: the centred
    square, as tall as the image."""
    height, width = shape[:2]
    if roi is None:
        side = min(width, height)
        x0, y0 = (width - side) // 2, (height - side) // 2
        return x0, y0, x0 + side, y0 + side
    return (round(roi[0] * width), round(roi[1] * height), round(roi[2] * width), round(roi[3] * height))


class HandTracker(Protocol):
    def detect(self, rgb: np.ndarray, stamp_ms: int) -> HandLandmarks | None: ...

    def close(self) -> None: ...


class TrackerError(RuntimeError):
    pass


def _require_bundle(model_path: Path) -> None:
    if not Path(model_path).is_file():
        raise TrackerError(f"hand model {model_path} not found: run `make setup` "
                           "(python -m shared.camera.hand_model) or point tracking.model_path at a "
                           "hand_landmarker.task")


class MediaPipeHandTracker:
    """MediaPipe on a region of the image. Its palm detector sees the image shrunk to 192x192 px: on a whole
    848x480 frame a hand 70 cm below the camera is ~35 px there and is often missed (measured: 9 of 12 crops
    missed in some scenes); the centred square makes it 1.8 times larger, and every crop was found."""

    def __init__(self, model_path: Path, min_detection: float = 0.5, min_tracking: float = 0.5,
                 roi: tuple[float, float, float, float] | None = None, video: bool = True):
        _require_bundle(model_path)
        import mediapipe as mp
        from mediapipe.tasks.python import BaseOptions, vision

        self._mp = mp
        options = vision.HandLandmarkerOptions(
            base_options=BaseOptions(model_asset_path=str(model_path)),
            running_mode=vision.RunningMode.VIDEO if video else vision.RunningMode.IMAGE,
            num_hands=1, min_hand_detection_confidence=min_detection, min_hand_presence_confidence=min_tracking,
            min_tracking_confidence=min_tracking)
        try:
            self._landmarker = vision.HandLandmarker.create_from_options(options)
        except (RuntimeError, ValueError) as exc:
            raise TrackerError(f"cannot load the hand model {model_path}: {exc}") from None
        self._last_ms = -1
        self._video = video
        self.roi = roi

    def detect(self, rgb: np.ndarray, stamp_ms: int) -> HandLandmarks | None:
        stamp_ms = max(int(stamp_ms), self._last_ms + 1)  # VIDEO mode wants strictly increasing stamps
        self._last_ms = stamp_ms
        x0, y0, x1, y1 = region_of_interest(self.roi, rgb.shape)
        image = self._mp.Image(image_format=self._mp.ImageFormat.SRGB, data=np.ascontiguousarray(rgb[y0:y1, x0:x1]))
        result = self._landmarker.detect_for_video(image, stamp_ms) if self._video else self._landmarker.detect(image)
        if not result.hand_landmarks:
            return None
        pixels = np.array([[x0 + p.x * (x1 - x0), y0 + p.y * (y1 - y0)] for p in result.hand_landmarks[0]])
        score = result.handedness[0][0].score if result.handedness else 1.0
        return HandLandmarks(pixels, float(score), (x0, y0, x1, y1))

    def close(self) -> None:
        self._landmarker.close()


def palm_anchors() -> np.ndarray:
    """The palm detector's 2016 anchor centres (x, y in [0, 1]), in its output order: MediaPipe's SSD anchors
    for a 192 px input, strides 8, 16, 16, 16, two anchors a cell per layer (layers of one stride share a
    grid), fixed size (1 x 1)."""
    anchors = []
    for stride, per_cell in ((8, 2), (16, 6)):
        side = 192 // stride
        y, x = np.mgrid[0:side, 0:side]
        centres = np.column_stack([(x.ravel() + 0.5) / side, (y.ravel() + 0.5) / side])
        anchors.append(np.repeat(centres, per_cell, axis=0))
    return np.concatenate(anchors)


class PalmDetector:
    """MediaPipe's palm detector (the bundle's hand_detector.tflite) on LiteRT, decoded as MediaPipe does:
    boxes and seven keypoints relative to the anchors, sigmoid scores, overlapping detections averaged by
    score (weighted non-maximum suppression). Why: MediaPipe's graph took 47 ms to find a hand on this 2-core
    machine, this model alone 16 ms on two threads, and a find with the landmarks after it 35 ms."""

    SIZE = 192
    NMS_IOU = 0.3

    def __init__(self, content: bytes, threads: int, min_score: float):
        from ai_edge_litert.interpreter import Interpreter

        self._model = Interpreter(model_content=content, num_threads=threads)
        self._model.allocate_tensors()
        self._input = self._model.get_input_details()[0]["index"]
        outputs = {d["name"]: d["index"] for d in self._model.get_output_details()}
        self._boxes, self._scores = outputs["Identity"], outputs["Identity_1"]
        self._anchors = palm_anchors()
        self.min_score = min_score

    def detect(self, square: np.ndarray, min_score: float | None = None) -> tuple[np.ndarray, np.ndarray, float] | None:
        """The most confident palm in a square RGB image: its box (cx, cy, w, h) and keypoints (7 x 2), both
        as fractions of the image, and its score; None below `min_score` (default: the detector's)."""
        small = cv2.resize(square, (self.SIZE, self.SIZE), interpolation=cv2.INTER_AREA)
        np.multiply(small, np.float32(1 / 255), out=self._model.tensor(self._input)()[0])  # no reference kept
        self._model.invoke()
        scores = 1 / (1 + np.exp(-np.clip(self._model.get_tensor(self._scores)[0, :, 0], -100, 100)))
        found = np.nonzero(scores >= (self.min_score if min_score is None else min_score))[0]
        if found.size == 0:
            return None
        raw = self._model.get_tensor(self._boxes)[0, found] / self.SIZE
        anchors = np.tile(self._anchors[found], 9)  # offsets of the box centre, (not of w, h), of 7 keypoints
        anchors[:, 2:4] = 0
        decoded, scores = raw + anchors, scores[found]
        best = int(np.argmax(scores))
        overlapping = _iou(decoded[:, :4], decoded[best, :4]) > self.NMS_IOU
        weights = scores[overlapping] / scores[overlapping].sum()
        merged = weights @ decoded[overlapping]
        return merged[:4], merged[4:].reshape(7, 2), float(scores[best])


def _iou(boxes: np.ndarray, box: np.ndarray) -> np.ndarray:
    """Intersection over union of (cx, cy, w, h) boxes with one box."""
    lo = np.maximum(boxes[:, :2] - boxes[:, 2:] / 2, box[:2] - box[2:] / 2)
    hi = np.minimum(boxes[:, :2] + boxes[:, 2:] / 2, box[:2] + box[2:] / 2)
    inter = np.prod(np.clip(hi - lo, 0, None), axis=1)
    return inter / (np.prod(boxes[:, 2:], axis=1) + np.prod(box[2:]) - inter)


class LandmarkModelTracker:
    """MediaPipe's hand models run on LiteRT as MediaPipe's VIDEO mode runs them: the palm detector finds a
    hand in the region of interest when there is none to follow, the landmark model then follows it on the
    rectangle the last frame's landmarks give. Why: MediaPipe runs the landmark model on one core with its
    graph around it, 18-26 ms a frame on this 2-core machine, and takes ~47 ms to find a hand; here the
    landmark model takes 9-13 ms on `threads` cores, and its landmarks are MediaPipe's within 0.06 px (p95,
    measured on the demo recording).

    While no hand is followed, every other palm search looks at a window two thirds the region's size (ZOOM)
    instead of the whole region: around a palm the last search saw but scored below `min_detection` (from
    FAINT up), else at each corner of the region in turn. A hand too small for the region shrunk to 192 px
    is seen there at 2.25 times the area (measured on tuning hands 66 cm below the camera, their fingers on
    the marker's white sheet: 0.32 and 0.035 in the region, where 0.5 is needed; 0.83-0.96 in windows of 2/3
    the side holding them). A frame still costs one palm search; a hand that comes into view may be found
    one frame later, a small one within eight frames.

    Unlike MediaPipe, a palm found in one frame gets its landmarks in the next: the palm detector (~16 ms)
    and the landmark model (~10 ms) with the fingertip's geometry after them took longer than a camera
    period (~35 ms), so each frame a hand was found in was one a live camera dropped. The hand is reported
    a frame (33 ms) later; the palm's rectangle, the hand's box more than doubled, still holds it."""

    SIZE = 224  # the landmark model's input, px (both models)
    RECT_LANDMARKS = (0, 1, 2, 3, 5, 6, 9, 10, 13, 14, 17, 18)  # the palm and the finger bases frame the hand
    RECT_SCALE, RECT_SHIFT_Y = 2.0, -0.1  # the hand's box doubled, moved a tenth toward the fingers
    PALM_SCALE, PALM_SHIFT_Y = 2.6, -0.5  # the palm's box to the whole hand's (MediaPipe's hand detector graph)
    FAINT, ZOOM = 0.1, 2 / 3  # a palm scored this high is looked at closer, in a window this part of the region

    def __init__(self, model_path: Path, min_detection: float = 0.5, min_tracking: float = 0.5,
                 roi: tuple[float, float, float, float] | None = None, threads: int = 2, model: str = "full"):
        _require_bundle(model_path)
        from ai_edge_litert.interpreter import Interpreter

        try:
            with zipfile.ZipFile(model_path) as bundle:
                missing = {LANDMARK_MODELS[model], PALM_MODEL} - set(bundle.namelist())
                if missing:
                    raise TrackerError(f"{model_path} has no {', '.join(sorted(missing))}: run `make setup`")
                landmarks, palm = bundle.read(LANDMARK_MODELS[model]), bundle.read(PALM_MODEL)
            self._model = Interpreter(model_content=landmarks, num_threads=threads)
            self._palm = PalmDetector(palm, threads, min_detection)
        except TrackerError:
            raise
        except (zipfile.BadZipFile, ValueError, RuntimeError) as exc:
            raise TrackerError(f"cannot load the hand models from {model_path}: {exc}") from None
        self._model.allocate_tensors()
        self._input = self._model.get_input_details()[0]["index"]
        outputs = {d["name"]: d["index"] for d in self._model.get_output_details()}
        # the model's outputs: landmarks (21 x, y, z in input px), hand presence, handedness (both sigmoid)
        self._landmarks, self._presence, self._handedness = outputs["Identity"], outputs["Identity_1"], \
            outputs["Identity_2"]
        self.min_tracking = min_tracking
        self.roi = roi
        self._followed: np.ndarray | None = None  # last frame's landmarks, px
        self._palm_found: tuple[np.ndarray, tuple[int, ...]] | None = None  # last frame's palm: rectangle, view
        self._closer: tuple[int, int, int, int] | None = None  # where last frame's search saw a faint palm
        self._searches = 0  # palm searches since a hand was last followed

    def detect(self, rgb: np.ndarray, stamp_ms: int) -> HandLandmarks | None:
        hand = None
        if self._followed is not None:
            height, width = rgb.shape[:2]
            hand = self._hand_in(rgb, self._rect(self._followed), (0, 0, width, height))
        elif self._palm_found is not None:
            hand = self._hand_in(rgb, *self._palm_found)
            self._palm_found = None
        else:
            region = region_of_interest(self.roi, rgb.shape)
            if self._searches % 2 == 0:
                self._palm_found = self._find_palm(rgb, region, self.FAINT)
            else:
                corner = search_windows(region, self.ZOOM)[self._searches // 2 % 4]
                self._palm_found, self._closer = self._find_palm(rgb, self._closer or corner), None
            self._searches += 1
        self._followed = hand.pixels if hand is not None else None
        if hand is not None:
            self._searches = 0  # once lost, the whole region first
        return hand

    def _find_palm(self, rgb: np.ndarray, region: tuple[int, ...],
                   faint: float | None = None) -> tuple[np.ndarray, tuple[int, ...]] | None:
        """A palm in `region` (x0, y0, x1, y1 px): the hand's rectangle from it (model input px → image px) and
        the region; None without one. A palm scored from `faint` up to the detector's threshold: None, and
        the window around it to look at next (`_closer`)."""
        x0, y0, x1, y1 = region
        side = max(x1 - x0, y1 - y0)
        square = rgb[y0:y1, x0:x1]
        if square.shape[0] != square.shape[1]:  # padded at the bottom or right, as MediaPipe does
            square = cv2.copyMakeBorder(square, 0, side - square.shape[0], 0, side - square.shape[1],
                                        cv2.BORDER_CONSTANT, value=0)
        palm = self._palm.detect(square, faint)
        if palm is None:
            return None
        box, keypoints, score = palm
        box, keypoints = box * side, keypoints * side  # px of the square
        if score < self._palm.min_score:
            self._closer = window_around(box[:2] + [x0, y0], region, self.ZOOM)
            return None
        angle = np.pi / 2 - np.arctan2(keypoints[0, 1] - keypoints[2, 1], keypoints[2, 0] - keypoints[0, 0])
        turn = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
        centre = box[:2] + turn @ [0.0, self.PALM_SHIFT_Y * box[3]] + [x0, y0]
        return self._affine(centre, turn, max(box[2], box[3]) * self.PALM_SCALE), (x0, y0, x1, y1)

    def _hand_in(self, rgb: np.ndarray, tensor_to_image: np.ndarray, view: tuple[int, ...]) -> HandLandmarks | None:
        crop = cv2.warpAffine(rgb, tensor_to_image, (self.SIZE, self.SIZE),
                              flags=cv2.WARP_INVERSE_MAP | cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
        np.multiply(crop, np.float32(1 / 255), out=self._model.tensor(self._input)()[0])  # in place: no copy
        self._model.invoke()
        if float(self._model.get_tensor(self._presence)[0, 0]) < self.min_tracking:
            return None
        points = self._model.get_tensor(self._landmarks).reshape(21, 3)[:, :2]
        right = float(self._model.get_tensor(self._handedness)[0, 0])
        return HandLandmarks(points @ tensor_to_image[:, :2].T + tensor_to_image[:, 2], max(right, 1 - right), view)

    def _rect(self, pixels: np.ndarray) -> np.ndarray:
        """The affine map from the model's input pixels to the image: a square around the hand, turned so the
        fingers point up in it (MediaPipe's rectangle from landmarks)."""
        wrist = pixels[0]
        knuckles = ((pixels[5] + pixels[13]) / 2 + pixels[9]) / 2
        angle = np.pi / 2 - np.arctan2(wrist[1] - knuckles[1], knuckles[0] - wrist[0])
        turn = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
        points = pixels[list(self.RECT_LANDMARKS)]
        middle = (points.min(axis=0) + points.max(axis=0)) / 2
        in_rect = (points - middle) @ turn  # the points in the turned rectangle's axes
        low, high = in_rect.min(axis=0), in_rect.max(axis=0)
        size = high - low
        centre = middle + turn @ ((low + high) / 2 + [0.0, self.RECT_SHIFT_Y * size[1]])
        return self._affine(centre, turn, size.max() * self.RECT_SCALE)

    def _affine(self, centre: np.ndarray, turn: np.ndarray, side_px: float) -> np.ndarray:
        """Model input px → image px for a square of side_px around centre, turned by `turn`."""
        scale = turn * (side_px / self.SIZE)
        return np.hstack([scale, (centre - scale @ [self.SIZE / 2, self.SIZE / 2])[:, None]])

    def close(self) -> None:
        pass


def hand_tracker(cfg: TrackingConfig) -> HandTracker:
    if cfg.tracker == "mediapipe":
        return MediaPipeHandTracker(cfg.model_path, cfg.min_detection_confidence, cfg.min_tracking_confidence,
                                    cfg.roi)
    return LandmarkModelTracker(cfg.model_path, cfg.min_detection_confidence, cfg.min_tracking_confidence,
                                cfg.roi, cfg.threads, cfg.landmark_model)
