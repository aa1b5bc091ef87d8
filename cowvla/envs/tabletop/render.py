"""OpenCV rendering of the table: a static cluttered background, the things on it, the arm.

Geometry is scaled from table units to any square image size; points are passed to OpenCV in
fixed point (``shift=4``) so that motion below a pixel is still visible through anti-aliasing.
Per frame, only the moving parts are drawn over a per-episode static layer (background and
receptacles), which keeps a 64 px frame well under 0.1 ms.
"""

from __future__ import annotations

import zlib
from functools import lru_cache

import cv2
import numpy as np

from cowvla.envs.tabletop.catalog import BUTTON_BASE_HALF, BUTTON_RADIUS, OBJECT_HALF, OBJECT_NAMES, OBJECTS, RECEPTACLE_NAMES, RECEPTACLES
from cowvla.envs.tabletop.world import WorldState

MIN_SIZE, MAX_SIZE = 32, 224
_SHIFT = 4
_ONE = 1 << _SHIFT
_AA = cv2.LINE_AA

# The arm: a two-link planar arm whose base sits just below the bottom edge of the image.
ARM_BASE = np.array([0.5, 1.04])
LINK1, LINK2 = 0.62, 0.56  # reaches every corner of the end-effector box
_LINK1_W, _LINK2_W, _BASE_R, _ELBOW_R = 0.07, 0.055, 0.08, 0.04
_WRIST_BACK = 0.045  # the wrist sits behind the end effector, the fingers straddle it
_PALM_HALF, _PALM_W, _FINGER_LEN, _FINGER_W = 0.075, 0.025, 0.08, 0.022
_FINGER_OPEN, _FINGER_CLOSED = 0.07, 0.045
_LINK_RGB, _JOINT_RGB, _FINGER_RGB = (170, 175, 190), (85, 90, 105), (55, 60, 72)
_HELD_SCALE = 1.15  # a lifted object looks a little bigger

_SHAPES = {
    "square": np.array([(-1, -1), (1, -1), (1, 1), (-1, 1)]) * 0.87,
    "triangle": np.array([(0, -1.15), (1.05, 0.8), (-1.05, 0.8)]),
    "diamond": np.array([(0, -1.2), (1.1, 0), (0, 1.2), (-1.1, 0)]),
}
_OBJECT_SHAPES = [OBJECTS[n][0] for n in OBJECT_NAMES]
_OBJECT_RGB = [OBJECTS[n][1] for n in OBJECT_NAMES]
_OBJECT_EDGE = [tuple(int(c * 0.45) for c in rgb) for rgb in _OBJECT_RGB]


def check_image_size(image_size: int) -> int:
    """The image size, if rendering supports it."""
    if not isinstance(image_size, (int, np.integer)) or not MIN_SIZE <= image_size <= MAX_SIZE:
        raise ValueError(f"unsupported image size {image_size!r}; expected an integer in {MIN_SIZE}..{MAX_SIZE}")
    return int(image_size)


def to_pixels(p: np.ndarray, size: int) -> np.ndarray:
    """Table units to pixel coordinates, pixel-centre convention (pixel ``i`` spans ``[i-0.5, i+0.5]``)."""
    return p * size - 0.5


def _fixed(p: np.ndarray, size: int) -> np.ndarray:
    return np.round(to_pixels(p, size) * _ONE).astype(np.int64)


def _px(length: float, size: int) -> int:
    """A line thickness in whole pixels (OpenCV does not shift thicknesses)."""
    return max(1, int(round(length * size)))


def _radius(length: float, size: int) -> int:
    """A radius in fixed point."""
    return max(_ONE, int(round(length * size * _ONE)))


@lru_cache(maxsize=64)
def background(scene: str, size: int, clutter: float = 1.0) -> np.ndarray:
    """The static, cluttered, textured table of a scene (read-only ``(size, size, 3)`` uint8).

    Drawn once at the largest size and resized, so every resolution shows the same scene.
    Only desaturated colours are used, so no clutter can pass for an object. ``clutter``
    scales how many clutter shapes are drawn (1: 30-44, 0: a plain grained table); a lower
    clutter keeps the same first shapes, so it is the same scene with less on it.
    """
    rng = np.random.default_rng(zlib.crc32(scene.encode()))
    n = MAX_SIZE
    tone = rng.uniform(135, 185) + rng.normal(0, 8, 3)
    yy, xx = np.mgrid[0:n, 0:n].astype(np.float32)
    angle, freq = rng.uniform(0, np.pi), rng.uniform(0.15, 0.35)
    along = xx * np.cos(angle) + yy * np.sin(angle)
    across = -xx * np.sin(angle) + yy * np.cos(angle)
    grain = np.sin(along * freq + 3.0 * np.sin(across * 0.04 + rng.uniform(0, 6)))
    img = tone[None, None] + 9.0 * grain[..., None] + rng.normal(0, 5, (n, n, 1))
    img = np.clip(img, 0, 255).astype(np.uint8)
    shapes = int(rng.integers(30, 45))
    for _ in range(int(round(clutter * shapes))):
        overlay = img.copy()
        grey = rng.uniform(60, 190)  # never as light as the plate
        colour = tuple(float(c) for c in np.clip(grey + rng.normal(0, 10, 3), 0, 255))
        centre = rng.uniform(0, n, 2)
        extent = rng.uniform(6, 36, 2)
        kind = rng.integers(4)
        if kind == 0:
            box = cv2.boxPoints((tuple(centre), tuple(extent), rng.uniform(0, 180)))
            cv2.fillConvexPoly(overlay, np.round(box).astype(np.int32), colour, _AA)
        elif kind == 1:
            cv2.circle(overlay, tuple(int(c) for c in centre), int(extent[0] / 2), colour, -1, _AA)
        elif kind == 2:
            end = centre + rng.normal(0, 40, 2)
            cv2.line(overlay, tuple(int(c) for c in centre), tuple(int(c) for c in end), colour, int(rng.integers(1, 4)), _AA)
        else:
            cv2.ellipse(overlay, (tuple(centre), tuple(extent * 1.5), rng.uniform(0, 180)), colour, 2, _AA)
        alpha = rng.uniform(0.25, 0.6)
        img = cv2.addWeighted(overlay, alpha, img, 1 - alpha, 0)
    img = cv2.GaussianBlur(img, (3, 3), 0)
    out = cv2.resize(img, (size, size), interpolation=cv2.INTER_AREA) if size != n else img
    out.setflags(write=False)
    return out


def static_layer(scene: str, state: WorldState, b: int, size: int, clutter: float = 1.0) -> np.ndarray:
    """Background plus the receptacles and button base of environment ``b``: ``(size, size, 3)``."""
    img = background(scene, size, clutter).copy()
    for kind, pos in zip(state.rec_kind[b], state.rec_pos[b]):
        if kind < 0:
            continue
        name = RECEPTACLE_NAMES[kind]
        c = tuple(_fixed(pos, size).tolist())
        if name == "plate":
            cv2.circle(img, c, _radius(0.112, size), (226, 226, 220), -1, _AA, _SHIFT)
            cv2.circle(img, c, _radius(0.1, size), (185, 185, 180), _px(0.012, size), _AA, _SHIFT)
        elif name == "bowl":
            cv2.circle(img, c, _radius(0.1, size), (65, 75, 95), -1, _AA, _SHIFT)
            cv2.circle(img, c, _radius(0.068, size), (110, 125, 150), -1, _AA, _SHIFT)
        else:
            half = np.array(RECEPTACLES[name].half)
            lo, hi = _fixed(pos - half, size), _fixed(pos + half, size)
            cv2.rectangle(img, tuple(lo.tolist()), tuple(hi.tolist()), (150, 100, 45), -1, _AA, _SHIFT)
            for x in np.arange(pos[0] - half[0] + 0.04, pos[0] + half[0], 0.04):
                top, bottom = _fixed(np.array([x, pos[1] - half[1]]), size), _fixed(np.array([x, pos[1] + half[1]]), size)
                cv2.line(img, tuple(top.tolist()), tuple(bottom.tolist()), (115, 72, 30), 1, _AA, _SHIFT)
            cv2.rectangle(img, tuple(lo.tolist()), tuple(hi.tolist()), (90, 55, 20), _px(0.015, size), _AA, _SHIFT)
    if state.has_button[b]:
        half = np.full(2, BUTTON_BASE_HALF)
        lo, hi = _fixed(state.button_pos[b] - half, size), _fixed(state.button_pos[b] + half, size)
        cv2.rectangle(img, tuple(lo.tolist()), tuple(hi.tolist()), (60, 62, 68), -1, _AA, _SHIFT)
        cv2.rectangle(img, tuple(lo.tolist()), tuple(hi.tolist()), (150, 150, 155), _px(0.01, size), _AA, _SHIFT)
    return img


def arm_joints(ee: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Elbow and unit forearm direction ``(B, 2)`` each, by two-link inverse kinematics.

    The elbow always bends the same way, so the arm never flips between frames.
    """
    d = ee - ARM_BASE
    dist = np.clip(np.linalg.norm(d, axis=1), abs(LINK1 - LINK2) + 1e-3, LINK1 + LINK2 - 1e-3)
    bend = np.arccos(np.clip((LINK1**2 + dist**2 - LINK2**2) / (2 * LINK1 * dist), -1.0, 1.0))
    angle = np.arctan2(d[:, 1], d[:, 0]) + bend
    elbow = ARM_BASE + LINK1 * np.stack([np.cos(angle), np.sin(angle)], axis=1)
    fore = ee - elbow
    return elbow, fore / np.linalg.norm(fore, axis=1, keepdims=True)


class FrameRenderer:
    """Draws the moving parts of a batch of environments over their static layers.

    Parameters:
        size: square image size in pixels.
    """

    def __init__(self, size: int):
        self.size = size
        s = size
        self._link1_w, self._link2_w, self._palm_w, self._finger_w = (_px(w, s) for w in (_LINK1_W, _LINK2_W, _PALM_W, _FINGER_W))
        self._base_r, self._elbow_r = _radius(_BASE_R, s), _radius(_ELBOW_R, s)
        self._button_r = _radius(BUTTON_RADIUS, s)
        self._base = tuple(_fixed(ARM_BASE, s).tolist())
        self._obj_half = OBJECT_HALF * s * _ONE
        # A one-pixel outline would swamp a 4 px object at 32 px.
        self._edge = 1 if s >= 48 else 0
        self._polys = {k: v * self._obj_half for k, v in _SHAPES.items()}

    def render(self, static: np.ndarray, state: WorldState, rows: np.ndarray, image: np.ndarray, mask: np.ndarray) -> None:
        """Render environments ``rows`` into ``image`` (B, H, W, 3) and ``mask`` (B, H, W) uint8, in place.

        The mask is the arm's anti-aliased coverage, so it is non-zero on every pixel the arm
        changes; everything outside it is background or objects.
        """
        s = self.size
        st = _select_rows(state, rows)
        elbow, fore = arm_joints(st.ee)
        perp = np.stack([-fore[:, 1], fore[:, 0]], axis=1)
        wrist = st.ee - _WRIST_BACK * fore
        spread = np.where(st.closed, _FINGER_CLOSED, _FINGER_OPEN)[:, None] * perp
        tip = _FINGER_LEN * fore
        arm_points = np.stack(
            [elbow, wrist, wrist - _PALM_HALF * perp, wrist + _PALM_HALF * perp,
             wrist - spread, wrist - spread + tip, wrist + spread, wrist + spread + tip], axis=1,
        )  # (n, 8, 2)
        arm = _fixed(arm_points, s).tolist()
        obj_px = to_pixels(st.obj_pos, s) * _ONE  # (n, K, 2)
        ee_px = to_pixels(st.ee, s) * _ONE
        button = _fixed(st.button_pos, s).tolist()
        order = np.argsort(st.obj_z, axis=1).tolist()
        for i, b in enumerate(rows.tolist()):
            img, m = image[b], mask[b]
            img[:] = static[b]
            m[:] = 0
            if st.has_button[i]:
                colour = (60, 190, 80) if st.pressed[i] else (225, 45, 45)
                cv2.circle(img, tuple(button[i]), self._button_r, colour, -1, _AA, _SHIFT)
            held = st.held[i]
            for k in order[i]:
                if st.obj_kind[i, k] >= 0 and k != held:
                    self._object(img, st.obj_kind[i, k], obj_px[i, k], 1.0)
            if held >= 0:
                self._object(img, st.obj_kind[i, held], ee_px[i], _HELD_SCALE)
            self._arm(img, arm[i], (_LINK_RGB, _JOINT_RGB, _FINGER_RGB), _AA)
            self._arm(m, arm[i], (255, 255, 255), _AA)

    def _object(self, img: np.ndarray, kind: int, centre: np.ndarray, scale: float) -> None:
        shape, rgb, edge = _OBJECT_SHAPES[kind], _OBJECT_RGB[kind], _OBJECT_EDGE[kind]
        if shape == "circle":
            c, r = tuple(np.round(centre).astype(int).tolist()), int(self._obj_half * scale)
            cv2.circle(img, c, r, rgb, -1, _AA, _SHIFT)
            if self._edge:
                cv2.circle(img, c, r, edge, self._edge, _AA, _SHIFT)
            return
        pts = np.round(centre + self._polys[shape] * scale).astype(np.int32)
        cv2.fillConvexPoly(img, pts, rgb, _AA, _SHIFT)
        if self._edge:
            cv2.polylines(img, [pts], True, edge, self._edge, _AA, _SHIFT)

    def _arm(self, img: np.ndarray, p: list, colours: tuple, line: int) -> None:
        link, joint, finger = colours
        elbow, wrist, palm_a, palm_b, f1a, f1b, f2a, f2b = (tuple(q) for q in p)
        cv2.line(img, self._base, elbow, link, self._link1_w, line, _SHIFT)
        cv2.line(img, elbow, wrist, link, self._link2_w, line, _SHIFT)
        cv2.circle(img, self._base, self._base_r, joint, -1, line, _SHIFT)
        cv2.circle(img, elbow, self._elbow_r, joint, -1, line, _SHIFT)
        cv2.line(img, palm_a, palm_b, joint, self._palm_w, line, _SHIFT)
        cv2.line(img, f1a, f1b, finger, self._finger_w, line, _SHIFT)
        cv2.line(img, f2a, f2b, finger, self._finger_w, line, _SHIFT)


def _select_rows(state: WorldState, rows: np.ndarray) -> WorldState:
    return WorldState(**{k: v[rows] for k, v in vars(state).items()})
