"""The geometric cue: the row's vanishing direction in the RGB frame, without training.

Canopy edges, post tops, wires and lane edges run along the row, so in the image they
converge at the row's vanishing point. Edges (Canny) -> line segments (probabilistic Hough)
-> a voting vanishing point: candidates are intersections of pairs of long segments, each
scored by the length of the segments that point at it (angle to the line from their middle
to the candidate within ``angle_tol_deg``). Nearly horizontal segments (the horizon, the
ground's texture) and nearly vertical ones (posts, trunks) say nothing about the direction
and are left out.

Camera-agnostic given the intrinsics: the bearing is exact for any yaw and pitch with
square pixels, ``bearing_rad = atan2(cx - vx, hypot(fx, cy - vy))`` (REP 103: > 0 when the
row runs left of the optical axis; a camera turned towards the row's left side sees it run to
the right, the ``left`` class). The confidence is the share of the segments' length that
votes for the winner, times how many segments vote (a single line is weak), times the balance
of votes from the two sides of the vanishing point (a row seen down its middle has lines on
both sides; a wall filling the view does not).

:func:`fuse` combines it with the network's probabilities (and its heading, if it has one),
weighted by the two confidences; with no network it is the whole answer. numpy/OpenCV only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from vinenav.core.camera import Intrinsics
from vinenav.core.settings import CnnControlConfig
from vinenav.core.types import LABELS, Prediction

#: The cue works on frames this wide (larger ones are shrunk first: the same cost at any size).
WORK_WIDTH_PX = 160


@dataclass(frozen=True)
class VanishingConfig:
    """How segments are found and counted."""

    min_length_share: float = 0.06  # segments shorter than this share of the width are noise
    angle_tol_deg: float = 2.5
    min_slope_deg: float = 8.0  # from horizontal
    max_slope_deg: float = 84.0
    max_pitch_deg: float = 20.0  # the row's point lies within this of the camera's horizon
    max_segments: int = 60
    max_candidates: int = 300
    full_support_segments: int = 8
    boundary_deg: float = 10.0  # class boundary of the bearing (|bearing| below it: center)
    softness_deg: float = 3.0  # width of the soft class boundary


@dataclass(frozen=True)
class RowDirection:
    """The estimated vanishing point (pixels of the frame given) and what it means."""

    vx_px: float
    vy_px: float
    bearing_rad: float
    confidence: float
    segments: int


def segments(gray: np.ndarray, config: VanishingConfig) -> np.ndarray:
    """Line segments (N, 4) x1 y1 x2 y2 of an 8-bit grey frame, with slopes in range."""
    h, w = gray.shape
    # A light blur first: leaf and soil texture would otherwise flood Canny (and Hough's time).
    smooth = cv2.GaussianBlur(gray, (3, 3), 0)
    med = _median_u8(smooth)  # thresholds follow the exposure
    edges = cv2.Canny(smooth, max(10.0, 0.66 * med), max(30.0, 1.33 * med))
    min_len = max(8, int(config.min_length_share * w))
    found = cv2.HoughLinesP(
        edges,
        1,
        math.pi / 90,
        threshold=max(12, min_len // 2),
        minLineLength=min_len,
        maxLineGap=max(2, min_len // 4),
    )
    if found is None:
        return np.zeros((0, 4), np.float64)
    seg = found.reshape(-1, 4).astype(np.float64)
    dx, dy = seg[:, 2] - seg[:, 0], seg[:, 3] - seg[:, 1]
    slope = np.degrees(np.arctan2(np.abs(dy), np.abs(dx)))
    keep = (slope >= config.min_slope_deg) & (slope <= config.max_slope_deg)
    seg = seg[keep]
    length = np.hypot(seg[:, 2] - seg[:, 0], seg[:, 3] - seg[:, 1])
    return seg[np.argsort(-length)[: config.max_segments]]


def _median_u8(image: np.ndarray) -> float:
    """``np.median`` of an 8-bit image from its histogram (one pass instead of a partition):
    the mean of the two middle order statistics for an even count, as numpy gives."""
    hist = cv2.calcHist([image], [0], None, [256], [0, 256]).reshape(-1)
    cum = np.cumsum(hist)
    n = int(cum[-1])
    lo, hi = np.searchsorted(cum, ((n - 1) // 2 + 1, n // 2 + 1))
    return (float(lo) + float(hi)) / 2.0


def vanishing_point(
    seg: np.ndarray, fx: float, cx: float, cy: float, config: VanishingConfig
) -> tuple[float, float, float, int, float] | None:
    """(vx, vy, share of length voting, voters, side balance) of the best candidate, or None."""
    n = len(seg)
    if n < 2:
        return None
    x1, y1, x2, y2 = seg[:, 0], seg[:, 1], seg[:, 2], seg[:, 3]
    dx, dy = x2 - x1, y2 - y1
    length = np.hypot(dx, dy)
    ux, uy = dx / length, dy / length
    mx, my = (x1 + x2) / 2, (y1 + y2) / 2
    # Homogeneous lines (x1, y1, 1) x (x2, y2, 1); candidates = pairwise intersections of the
    # longest segments. The cross products written out: np.cross costs more than the rest.
    la, lb, lc = y1 - y2, x2 - x1, x1 * y2 - y1 * x2
    k = min(n, int(math.sqrt(2 * config.max_candidates)) + 1)
    i, j = _pairs(k)
    px = lb[i] * lc[j] - lc[i] * lb[j]
    py = lc[i] * la[j] - la[i] * lc[j]
    pw = la[i] * lb[j] - lb[i] * la[j]
    ok = np.abs(pw) > 1e-9
    cand_x, cand_y = px[ok] / pw[ok], py[ok] / pw[ok]
    # A row's vanishing point lies near the camera's horizon (the ground is level within
    # max_pitch_deg) and at most ~72 deg off the axis.
    inside = (np.abs(cand_x - cx) < 3.0 * fx) & (
        np.abs(cand_y - cy) < fx * math.tan(math.radians(config.max_pitch_deg))
    )
    cand_x = cand_x[inside][: config.max_candidates]
    cand_y = cand_y[inside][: config.max_candidates]
    if len(cand_x) == 0:
        return None
    # Votes: |cos| of the angle between a segment and the line from its middle to the
    # candidate above cos(angle_tol), compared squared (no square root, no division).
    tx = cand_x[:, None] - mx[None, :]  # (C, N)
    ty = cand_y[:, None] - my[None, :]
    dot = tx * ux + ty * uy
    cos_tol = math.cos(math.radians(config.angle_tol_deg))
    votes = dot * dot > (cos_tol * cos_tol) * (tx * tx + ty * ty)
    score = votes @ length
    best = int(np.argmax(score))
    vx, vy = float(cand_x[best]), float(cand_y[best])
    voters = votes[best]
    # Refine: the point nearest (least squares, length-weighted) to all the voting lines:
    # a 2 x 2 system with normals (-uy, ux), solved in closed form.
    nx, ny = -uy[voters], ux[voters]
    wts = length[voters]
    offset = nx * mx[voters] + ny * my[voters]
    a11, a12, a22 = float(wts @ (nx * nx)), float(wts @ (nx * ny)), float(wts @ (ny * ny))
    b1, b2 = float(wts @ (nx * offset)), float(wts @ (ny * offset))
    if _well_conditioned(a11, a12, a22):
        det = a11 * a22 - a12 * a12
        vx, vy = (a22 * b1 - a12 * b2) / det, (a11 * b2 - a12 * b1) / det
    share = float(score[best] / length.sum())
    left = float(length[voters & (mx < vx)].sum())
    right = float(length[voters & (mx >= vx)].sum())
    balance = min(left, right) / max(left + right, 1e-9) * 2.0  # 1: even, 0: one side only
    return vx, vy, share, int(voters.sum()), balance


@lru_cache(maxsize=64)
def _pairs(k: int) -> tuple[np.ndarray, np.ndarray]:
    """``np.triu_indices(k, 1)``, cached (read-only): it costs more than the candidates."""
    i, j = np.triu_indices(k, 1)
    i.setflags(write=False)
    j.setflags(write=False)
    return i, j


#: The refinement's limit on the 2 x 2 system's condition number (np.linalg.cond's 2-norm).
MAX_CONDITION = 1e8


def _well_conditioned(a11: float, a12: float, a22: float) -> bool:
    """Whether the symmetric positive semi-definite [[a11, a12], [a12, a22]] has a condition
    number below :data:`MAX_CONDITION`: its eigenvalues' ratio, in closed form."""
    mean = (a11 + a22) / 2.0
    spread = math.hypot((a11 - a22) / 2.0, a12)
    big, small = mean + spread, mean - spread
    return small > 0.0 and big < MAX_CONDITION * small


def estimate(
    rgb: np.ndarray,
    fx: float,
    cx: float,
    cy: float,
    config: VanishingConfig | None = None,
) -> RowDirection | None:
    """The row direction in an RGB (or grey) frame with focal length ``fx`` and principal
    point (``cx``, ``cy``) in its pixels; None when no two segments are found."""
    config = config or VanishingConfig()
    h, w = rgb.shape[:2]
    small = rgb
    # Halve (bilinear at exactly 2x is a 2x2 mean) while at least twice the working width,
    # then grey, then an area resize to the working width: about the edges of an area resize
    # of the grey frame at half the cost (the colour conversion runs on the small frame).
    while small.shape[1] >= 2 * WORK_WIDTH_PX:
        half = (small.shape[1] // 2, small.shape[0] // 2)
        small = cv2.resize(small, half, interpolation=cv2.INTER_LINEAR)
    gray = cv2.cvtColor(small, cv2.COLOR_RGB2GRAY) if small.ndim == 3 else small
    gray = np.ascontiguousarray(gray, dtype=np.uint8)
    if gray.shape[1] > WORK_WIDTH_PX:
        target = (WORK_WIDTH_PX, round(h * WORK_WIDTH_PX / w))
        gray = cv2.resize(gray, target, interpolation=cv2.INTER_AREA)
    scale = gray.shape[1] / w
    found = vanishing_point(segments(gray, config), fx * scale, cx * scale, cy * scale, config)
    if found is None:
        return None
    vx, vy, share, voters, balance = found
    vx, vy = vx / scale, vy / scale
    bearing = math.atan2(cx - vx, math.hypot(fx, cy - vy))
    support = min(1.0, voters / config.full_support_segments)
    # A wall filling the view (a large bearing) has lines on one side only: balance matters
    # less there, so it is blended in by how central the point is.
    central = math.exp(-((bearing / math.radians(25.0)) ** 2))
    confidence = share * support * ((1 - central) + central * (0.4 + 0.6 * balance))
    return RowDirection(vx, vy, bearing, float(min(1.0, confidence)), voters)


def bearing_probabilities(bearing_rad: float, config: VanishingConfig | None = None) -> np.ndarray:
    """Class probabilities (LABELS order) of a bearing: ``left`` for a row running right of
    the axis (bearing < -boundary), soft over ``softness_deg``."""
    config = config or VanishingConfig()
    b = math.degrees(bearing_rad)
    s = config.softness_deg

    def sig(x: float) -> float:
        return 1.0 / (1.0 + math.exp(-max(-60.0, min(60.0, x))))

    p_left = sig((-b - config.boundary_deg) / s)
    p_right = sig((b - config.boundary_deg) / s)
    p = np.array([p_left, max(0.0, 1.0 - p_left - p_right), p_right], np.float64)
    return p / p.sum()


@dataclass(frozen=True)
class Fused:
    """The backup's answer from the network and/or the cue."""

    probabilities: np.ndarray
    bearing_rad: float | None
    confidence: float


def fuse(
    net_probs: np.ndarray | None,
    cue: RowDirection | None,
    net_bearing_rad: float | None = None,
    cue_weight: float = 1.0,
    config: VanishingConfig | None = None,
) -> Fused | None:
    """Confidence-weighted mixture of the network's probabilities and the cue's (and of their
    bearings when both have one). The network's weight is its top probability, the cue's its
    confidence times ``cue_weight``; None when neither has anything to say."""
    parts: list[tuple[np.ndarray, float, float | None]] = []
    if net_probs is not None:
        p = np.asarray(net_probs, np.float64).reshape(len(LABELS))
        parts.append((p, float(p.max()), net_bearing_rad))
    if cue is not None and cue.confidence > 0.0 and cue_weight > 0.0:
        # An unsure cue leans to "no idea" (uniform), so its top probability is its confidence.
        c = cue.confidence
        p_cue = c * bearing_probabilities(cue.bearing_rad, config) + (1.0 - c) / len(LABELS)
        parts.append((p_cue, c * cue_weight, cue.bearing_rad))
    if not parts:
        return None
    weights = np.array([w for _, w, _ in parts])
    if weights.sum() <= 0.0:
        weights = np.ones(len(parts))
    probs = sum(w * p for (p, _, _), w in zip(parts, weights, strict=True)) / weights.sum()
    with_b = [(b, w) for (_, _, b), w in zip(parts, weights, strict=True) if b is not None]
    bearing = (
        sum(b * w for b, w in with_b) / sum(w for _, w in with_b)
        if with_b and sum(w for _, w in with_b) > 0
        else None
    )
    conf = float(np.max(probs))
    return Fused(np.asarray(probs, np.float64), bearing, conf)


def row_prediction(
    net: Prediction | None, rgb: np.ndarray, intr: Intrinsics, cnn: CnnControlConfig
) -> Prediction:
    """The planner's backup prediction under ``cnn.cue``: the network's as it is (off, or an
    output that is not three finite numbers: the planner refuses it), fused with the cue
    (fuse: probabilities and, where the network has one, bearings weighted by confidence), or
    the cue's alone (alone; uniform, so a stop, when it finds no row)."""
    if cnn.cue == "off" and net is not None:
        return net
    net_probs = None
    if net is not None and cnn.cue != "alone":
        net_probs = np.asarray(net.probabilities, np.float64).reshape(-1)
        if net_probs.shape != (len(LABELS),) or not np.all(np.isfinite(net_probs)):
            return net
    config = VanishingConfig(boundary_deg=cnn.cue_boundary_deg)
    cue = estimate(rgb, intr.fx, intr.cx, intr.cy, config)
    bearing = None if net is None or cnn.cue == "alone" else net.bearing_rad
    fused = fuse(net_probs, cue, net_bearing_rad=bearing, cue_weight=cnn.cue_weight, config=config)
    if fused is None:
        return Prediction.of(np.full(len(LABELS), 1.0 / len(LABELS)))
    return Prediction.of(fused.probabilities, fused.bearing_rad)
