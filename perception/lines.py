"""From grasp lines to trimmed, collision-free, antipodal image grasps (thesis chapter 2.5).

Generators propose lines (centre and closing direction) at the gripper's full opening. All lines
of a frame are checked in one vectorised pass, each sampled pixel by pixel against the frame's
label image:

1. drop lines whose ends lie on their object (it is wider than the stroke there);
2. trim each end toward the object, leaving ``contact_margin`` between finger and object;
3. drop lines whose finger footprints touch another region that is not clearly lower (its top
   less than ``clearance`` below this region's top); a lower neighbour is left to validation,
   which measures the depth under each finger;
4. antipodal check: at the outer two contacts (where the line enters and leaves the object) the
   closing direction must lie inside the friction cone of the surface normal.

Normals come from the gradient of the smoothed foreground mask (``antipodal_sigma_px``); on a
boundary shared with a touching object that gradient vanishes, so such contacts fail the test
(the neighbour is in the way there anyway).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from perception.types import GraspRect

FloatArray = npt.NDArray[np.float64]
NORMAL_PAD = 6  # [px] around the regions' bounding box (plus the blur's radius): normals at every contact


@dataclass(frozen=True)
class LineBatch:
    """Candidate lines of a frame, one row per line; sizes in pixels at each region's depth.

    Attributes:
        centres: (N, 2) [px]. dirs: (N, 2) unit closing directions.
        labels: (N,) region label of each line. sources: (N,) index into the source names.
        half_opening: (N,) half the gripper's stroke [px].
        margin, finger_width, finger_thickness: (N,) [px].
    """

    centres: FloatArray
    dirs: FloatArray
    labels: npt.NDArray[np.int32]
    sources: npt.NDArray[np.int32]
    half_opening: npt.NDArray[np.int64]
    margin: FloatArray
    finger_width: FloatArray
    finger_thickness: FloatArray


# 3x3 Sobel kernels, one column each for d/du and d/dv, rows in the order of a 3x3
# neighbourhood read row by row (dv = -1, 0, 1; du = -1, 0, 1 within each).
SOBEL_UV = np.array(
    [[-1, -1], [0, -2], [1, -1], [-2, 0], [0, 0], [2, 0], [-1, 1], [0, 2], [1, 1]], dtype=np.float64
)


@dataclass(frozen=True)
class NormalField:
    """Outward unit normals of the smoothed foreground, evaluated only where they are asked for.

    The 3x3 Sobel gradient is taken at the requested points alone (a gather of their
    neighbours), so the cost follows the number of contacts, not the window's area.
    """

    smooth: npt.NDArray[np.float32]  # blurred foreground (0..1) over the window
    origin: tuple[int, int]  # (u, v) of the window's top-left pixel

    def at(self, pts: FloatArray) -> FloatArray:
        """Normals (N, 2) at image points (N, 2)."""
        h, w = self.smooth.shape
        u = np.minimum(np.maximum(np.rint(pts[:, 0] - self.origin[0]).astype(np.intp), 1), w - 2)
        v = np.minimum(np.maximum(np.rint(pts[:, 1] - self.origin[1]).astype(np.intp), 1), h - 2)
        neighbours = (np.arange(-1, 2)[:, None] * w + np.arange(-1, 2)[None, :]).ravel()  # (9,)
        patch = self.smooth.ravel()[(v * w + u)[:, None] + neighbours]  # (N, 9): one gather
        gradient = patch @ SOBEL_UV  # (N, 2)
        norm = np.hypot(gradient[:, 0], gradient[:, 1]) + 1e-6
        return -gradient / norm[:, None]  # the gradient points into the object


def normal_field(
    labels: npt.NDArray[np.int32], window: tuple[int, int, int, int], sigma_px: float = 2.5
) -> NormalField:
    """Normals of ``labels > 0`` inside ``window`` = (x0, y0, x1, y1), padded and clipped.

    The outline is blurred with a Gaussian of ``sigma_px`` first: like the thesis's normal from
    the contour points within r_antipodal, this averages the outline's pixel steps and
    depth-noise ragged edges over a few pixels instead of taking them one by one.
    """
    h, w = labels.shape
    half = max(1, int(np.ceil(2 * sigma_px)))
    pad = half + NORMAL_PAD
    x0, y0 = max(window[0] - pad, 0), max(window[1] - pad, 0)
    x1, y1 = min(window[2] + pad, w), min(window[3] + pad, h)
    m = (labels[y0:y1, x0:x1] > 0).astype(np.float32)
    smooth = cv2.GaussianBlur(m, (2 * half + 1, 2 * half + 1), sigma_px)
    return NormalField(np.asarray(smooth, dtype=np.float32), (x0, y0))


def pixel_indices(
    shape: tuple[int, ...], u_px: FloatArray, v_px: FloatArray
) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.bool_]]:
    """Flat indices of the nearest pixels of an image of ``shape`` at (``u_px``, ``v_px``) [px]
    (clamped to the image) and where the points fall inside it; one set of indices serves
    several images of the frame (depth, the background)."""
    h, w = shape[:2]
    u = np.rint(u_px).astype(np.intp)
    v = np.rint(v_px).astype(np.intp)
    inside = (u >= 0) & (u < w) & (v >= 0) & (v < h)
    # Clamp with ufuncs in place: np.clip's Python wrapper costs more than the work here.
    np.minimum(np.maximum(u, 0, out=u), w - 1, out=u)
    np.minimum(np.maximum(v, 0, out=v), h - 1, out=v)
    return v * w + u, inside


def read_pixels(
    image: npt.NDArray[Any], index: npt.NDArray[np.intp], inside: npt.NDArray[np.bool_], outside: float
) -> npt.NDArray[Any]:
    """``image`` at flat pixel indices (:func:`pixel_indices`); ``outside`` where a point fell off it."""
    values = image.ravel()[index]
    values[~inside] = outside
    return values


def sample_uv(
    image: npt.NDArray[Any], u_px: FloatArray, v_px: FloatArray, outside: float
) -> tuple[npt.NDArray[Any], npt.NDArray[np.bool_]]:
    """Nearest-pixel values of ``image`` at (``u_px``, ``v_px``), two arrays of one shape [px];
    ``outside`` where a point falls off the image. Returns the values (``image``'s dtype) and
    where the points fall inside the image."""
    index, inside = pixel_indices(image.shape, u_px, v_px)
    return read_pixels(image, index, inside, outside), inside


@dataclass(frozen=True)
class LabelReader:
    """Nearest-pixel reads of a label image for points known to lie within a box around it.

    Points off the image read 0 (no region). When the box lies inside the image the image is
    read in place; otherwise once from a zero-padded copy. Either way a read is one flat gather
    with no bounds checks: sampling every line of a frame pixel by pixel is the generators'
    largest array operation.
    """

    flat: npt.NDArray[np.int32]
    origin: tuple[int, int]  # (u, v) of the flat image's first pixel
    width: int

    @staticmethod
    def around(labels: npt.NDArray[np.int32], lo: FloatArray, hi: FloatArray) -> LabelReader:
        """A reader for points (u, v) with ``lo`` <= point <= ``hi`` (each (2,) [px])."""
        h, w = labels.shape
        x0, y0 = int(np.floor(lo[0])) - 1, int(np.floor(lo[1])) - 1  # a pixel for rounding
        x1, y1 = int(np.ceil(hi[0])) + 2, int(np.ceil(hi[1])) + 2
        if x0 >= 0 and y0 >= 0 and x1 <= w and y1 <= h:
            return LabelReader(labels.ravel(), (0, 0), w)
        padded = np.zeros((y1 - y0, x1 - x0), labels.dtype)
        sx0, sy0, sx1, sy1 = max(x0, 0), max(y0, 0), min(x1, w), min(y1, h)
        if sx0 < sx1 and sy0 < sy1:
            padded[sy0 - y0 : sy1 - y0, sx0 - x0 : sx1 - x0] = labels[sy0:sy1, sx0:sx1]
        return LabelReader(padded.ravel(), (x0, y0), x1 - x0)

    def read(self, u_px: FloatArray, v_px: FloatArray) -> npt.NDArray[np.int32]:
        """Labels at (``u_px``, ``v_px``), arrays of one shape [px]; both are overwritten."""
        row = np.rint(v_px, out=v_px)
        row *= self.width
        row += np.rint(u_px, out=u_px)
        row -= self.origin[1] * self.width + self.origin[0]  # pixel indices: exact in float64
        return self.flat[row.astype(np.intp)]


_ALONG, _ACROSS = np.meshgrid(np.linspace(0.0, 1.0, 3), np.linspace(-0.5, 0.5, 5))
FOOTPRINT_ALONG = _ALONG.ravel()  # sample offsets in finger thicknesses, outward from the face
FOOTPRINT_ACROSS = _ACROSS.ravel()  # and in finger widths, across the closing direction


def finger_samples(
    centres: FloatArray,
    dirs: FloatArray,
    half_open: FloatArray,
    thickness_px: FloatArray | float,
    width_px: FloatArray | float,
) -> tuple[FloatArray, FloatArray]:
    """Sample points covering both finger footprints, outward from the inner faces.

    Returns their u and v [px], each (N, 2, S): candidate, finger (the -dir side first), sample.
    ``thickness_px`` and ``width_px`` are scalars or (N,) arrays (each candidate's own scale).
    Built as two (N, S) planes rather than one (N, 2, S, 2) broadcast: several times fewer
    temporaries for the thousand-odd candidates of a cluttered frame.
    """
    n = len(centres)
    # (N, S) for per-candidate sizes, (S,) for scalars; both broadcast against (N, 1) below.
    along = np.asarray(thickness_px, dtype=float)[..., None] * FOOTPRINT_ALONG
    across = np.asarray(width_px, dtype=float)[..., None] * FOOTPRINT_ACROSS
    outward = half_open[:, None] + along  # (N, S): distance from the centre along the closing line
    dx, dy = dirs[:, :1], dirs[:, 1:]
    base_u = centres[:, :1] - across * dy  # across the line: perp = (-dy, dx)
    base_v = centres[:, 1:] + across * dx
    du, dv = outward * dx, outward * dy
    u = np.empty((n, 2, len(FOOTPRINT_ALONG)))
    v = np.empty_like(u)
    np.subtract(base_u, du, out=u[:, 0])
    np.add(base_u, du, out=u[:, 1])
    np.subtract(base_v, dv, out=v[:, 0])
    np.add(base_v, dv, out=v[:, 1])
    return u, v


def grasps_from_lines(
    lines: LineBatch,
    labels: npt.NDArray[np.int32],
    normals: NormalField,
    cone_rad: float,
    source_names: tuple[str, ...],
    top_depth: FloatArray,
    clearance_m: float,
) -> list[GraspRect]:
    """Trim, collision-check and antipodal-check every line of the frame at once.

    ``top_depth`` (max label + 1,) holds each region's top depth [m] by label.
    """
    n = len(lines.centres)
    if n == 0:
        return []
    reach = int(lines.half_opening.max())
    t = np.arange(-reach, reach + 1, dtype=np.float64)
    # Every point read below lies within this of a line's centre: the line's half length, or a
    # finger's face (at most half a pixel and the margin beyond the line's end) plus its
    # thickness and half its width.
    extent = reach + 0.5 + float((lines.margin + lines.finger_thickness + lines.finger_width / 2).max())
    reader = LabelReader.around(
        labels, lines.centres.min(axis=0) - extent, lines.centres.max(axis=0) + extent
    )
    # Every line sampled pixel by pixel along its closing direction: (N, L) label values.
    values = reader.read(
        lines.centres[:, :1] + t * lines.dirs[:, :1],
        lines.centres[:, 1:] + t * lines.dirs[:, 1:],
    )
    within = np.abs(t)[None, :] <= lines.half_opening[:, None]
    own = (values == lines.labels[:, None]) & within
    rows = np.arange(n)
    ends_free = ~own[rows, reach - lines.half_opening] & ~own[rows, reach + lines.half_opening]
    keep = own.any(axis=1) & ends_free
    if not keep.any():
        return []
    idx = np.nonzero(keep)[0]
    own, centres, dirs = own[idx], lines.centres[idx], lines.dirs[idx]
    first = own.argmax(axis=1)
    last = own.shape[1] - 1 - own[:, ::-1].argmax(axis=1)
    entry = centres + (first - reach)[:, None] * dirs
    exit_ = centres + (last - reach)[:, None] * dirs
    inner = (last - first) / 2.0 + 0.5 + lines.margin[idx]  # half the trimmed opening
    mid = (entry + exit_) / 2.0
    u, v = finger_samples(mid, dirs, inner, lines.finger_thickness[idx], lines.finger_width[idx])
    hit = reader.read(u, v)
    own_label = lines.labels[idx][:, None, None]
    in_the_way = top_depth[hit] < top_depth[own_label] + clearance_m  # label 0 is +inf: free
    clear = ~((hit != own_label) & in_the_way).reshape(len(idx), -1).any(axis=1)
    cos_cone = np.cos(cone_rad)
    m = len(idx)
    normal = normals.at(np.concatenate([entry, exit_]))  # entry contacts, then exit contacts
    antipodal = ((normal[:m] * -dirs).sum(axis=1) >= cos_cone) & ((normal[m:] * dirs).sum(axis=1) >= cos_cone)
    ok = np.nonzero(clear & antipodal)[0]
    chosen = idx[ok]
    angles = (np.arctan2(dirs[ok, 1], dirs[ok, 0]) % np.pi).tolist()
    return [
        GraspRect((cu, cv), angle, 2 * half, width, source_names[source], label)
        for cu, cv, angle, half, width, source, label in zip(
            mid[ok, 0].tolist(),
            mid[ok, 1].tolist(),
            angles,
            inner[ok].tolist(),
            lines.finger_width[chosen].tolist(),
            lines.sources[chosen].tolist(),
            lines.labels[chosen].tolist(),
            strict=True,
        )
    ]
