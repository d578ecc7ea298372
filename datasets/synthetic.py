"""`synthetic`: a tiny procedural dataset with exact truth, for tests and examples.

Each sequence shows a random texture that expands about a known focus of
expansion (a camera flying forward, seen as a uniform zoom) and one dark
elliptical blob moving across it at a constant image velocity. It is cheap to
render (about a millisecond a frame at 320x240), exact, and independent of the
flight simulator, so the conformance suite and the runner's tests use it. It is
not a substitute for the simulator: there is no perspective, no range and no sky.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import cv2
import numpy as np
import pandas as pd

from datasets.model import Camera, Frame, Sequence, validate_sequence_id
from datasets.registry import register
from datasets.truth import truth_frame
from plumbing.params import param, validate

#: Blob motions, as image velocity directions (unit vectors, x right, y down).
MOTIONS: dict[str, tuple[float, float]] = {
    "left-to-right": (1.0, 0.0),
    "right-to-left": (-1.0, 0.0),
    "top-to-bottom": (0.0, 1.0),
    "diagonal": (0.7071, 0.7071),
}


@dataclass(frozen=True)
class SyntheticSequenceParams:
    """Parameters of one synthetic sequence.

    Attributes
    ----------
    width, height : int
        Image size in pixels.
    n_frames : int
        Number of frames.
    fps : float
        Frame rate.
    zoom_per_frame : float
        Relative expansion of the background per frame about the focus of
        expansion (0.01 = 1 %); 0 gives a still background.
    foe : tuple of float
        Focus of expansion as fractions of ``(width, height)``, in the project's
        pixel coordinates (origin at the image's top-left corner).
    blob_size : tuple of float
        Blob width and height in pixels.
    blob_speed : float
        Blob speed in pixels per frame.
    motion : str
        One of `MOTIONS`.
    noise_sigma : float
        Gaussian sensor noise, gray levels RMS.
    """

    width: int = param(320, integer=True, ge=16)
    height: int = param(240, integer=True, ge=16)
    n_frames: int = param(24, integer=True, ge=1)
    fps: float = param(15.0, gt=0)
    zoom_per_frame: float = param(0.01, ge=0)
    foe: tuple[float, float] = (0.5, 0.45)
    blob_size: tuple[float, float] = (40.0, 24.0)
    blob_speed: float = param(5.0, ge=0)
    motion: str = param("left-to-right", choices=tuple(MOTIONS))
    noise_sigma: float = param(2.0, ge=0)

    def __post_init__(self) -> None:
        validate(self)


class SyntheticSequence(Sequence):
    """One synthetic sequence (see the module docstring).

    Parameters
    ----------
    id : str
        Sequence id.
    params : SyntheticSequenceParams
        What to render.
    seed : int
        Seeds the texture and the noise.
    """

    def __init__(self, id: str, params: SyntheticSequenceParams, seed: int = 0) -> None:
        self.id = validate_sequence_id(id)
        self.params = params
        self.seed = seed
        self.camera = Camera.from_fov(params.width, params.height, 50.0, params.fps)
        self.meta = {"motion": params.motion, "zoom_per_frame": f"{params.zoom_per_frame:g}"}
        self.n_frames = params.n_frames

    def _blob_centre(self, k: int) -> tuple[float, float]:
        p = self.params
        dx, dy = MOTIONS[p.motion]
        start_x = p.width * (0.15 if dx > 0 else 0.85 if dx < 0 else 0.5)
        start_y = p.height * (0.2 if dy > 0 else 0.6)
        return (start_x + dx * p.blob_speed * k, start_y + dy * p.blob_speed * k)

    def _blob_box(self, k: int) -> tuple[float, float, float, float] | None:
        p = self.params
        cx, cy = self._blob_centre(k)
        w, h = p.blob_size
        x0, y0 = max(cx - w / 2, 0.0), max(cy - h / 2, 0.0)
        x1, y1 = min(cx + w / 2, float(p.width)), min(cy + h / 2, float(p.height))
        if x1 <= x0 or y1 <= y0:
            return None
        return (x0, y0, x1, y1)

    def _draw_blob(self, gray: np.ndarray, k: int) -> np.ndarray:
        """Composite the blob (level 20) with its exact area coverage as alpha.

        The ellipse is filled on a 4x supersampled patch and averaged down
        (``INTER_AREA``), so edge pixels get their covered fraction: exact, unlike
        OpenCV's anti-aliased fill, which spreads the edge by half a pixel.
        """
        box = self._blob_box(k)
        if box is None:
            return gray
        ss = 4
        px0, py0 = int(np.floor(box[0])), int(np.floor(box[1]))
        px1, py1 = int(np.ceil(box[2])), int(np.ceil(box[3]))
        cx, cy = self._blob_centre(k)
        w, h = self.params.blob_size
        mask = np.zeros(((py1 - py0) * ss, (px1 - px0) * ss), np.uint8)
        # Supersampled pixel (i, j) has its centre at patch coordinate (j + 0.5) / ss.
        centre = (round((cx - px0) * ss - 0.5), round((cy - py0) * ss - 0.5))
        axes = (round(w * ss / 2), round(h * ss / 2))
        cv2.ellipse(mask, centre, axes, 0.0, 0.0, 360.0, 255, -1, cv2.LINE_8)
        alpha = cv2.resize(mask, (px1 - px0, py1 - py0), interpolation=cv2.INTER_AREA)
        alpha = alpha.astype(np.float32) / 255.0
        patch = gray[py0:py1, px0:px1]
        gray[py0:py1, px0:px1] = patch * (1.0 - alpha) + 20.0 * alpha
        return gray

    def frames(self) -> Iterator[Frame]:
        p = self.params
        rng = np.random.default_rng(self.seed)
        texture = rng.normal(128.0, 60.0, (p.height, p.width)).astype(np.float32)
        texture = cv2.GaussianBlur(texture, (0, 0), 3.0)
        texture = cv2.normalize(texture, None, 30, 225, cv2.NORM_MINMAX)
        # The FOE in OpenCV's pixel coordinates (pixel centres at integers), half a
        # pixel up and left of the project's corner coordinates.
        fx, fy = p.foe[0] * p.width - 0.5, p.foe[1] * p.height - 0.5
        for k in range(p.n_frames):
            s = (1.0 + p.zoom_per_frame) ** k
            # Destination pixel q shows source point fx + (q - fx) / s: a zoom about the FOE.
            m = np.array([[s, 0.0, fx * (1 - s)], [0.0, s, fy * (1 - s)]])
            gray = cv2.warpAffine(
                texture,
                m,
                (p.width, p.height),
                flags=cv2.INTER_LINEAR,
                borderMode=cv2.BORDER_REFLECT,
            )
            gray = self._draw_blob(gray, k)
            if p.noise_sigma > 0:
                gray = gray + rng.normal(0.0, p.noise_sigma, gray.shape).astype(np.float32)
            image = cv2.cvtColor(np.clip(gray, 0, 255).astype(np.uint8), cv2.COLOR_GRAY2BGR)
            yield Frame(index=k, t=k / p.fps, image=image)

    def truth(self) -> pd.DataFrame:
        rows = []
        for k in range(self.params.n_frames):
            box = self._blob_box(k)
            if box is None:
                continue
            rows.append(
                {
                    "sequence": self.id,
                    "frame": k,
                    "t": k / self.params.fps,
                    "target": 0,
                    "x0": box[0],
                    "y0": box[1],
                    "x1": box[2],
                    "y1": box[3],
                    "range_m": np.nan,
                    "visible": 1.0,
                    "ttc_s": np.nan,
                    "collision": False,
                }
            )
        return truth_frame(rows, f"synthetic sequence {self.id!r}")


@dataclass(frozen=True)
class SyntheticParams:
    """Parameters of the `synthetic` dataset.

    Attributes
    ----------
    motions : tuple of str
        One sequence per listed blob motion (see `MOTIONS`).
    sequence : SyntheticSequenceParams
        Everything else, shared by the sequences.
    """

    motions: tuple[str, ...] = param(
        ("left-to-right", "diagonal"), choices=tuple(MOTIONS), each=True
    )
    sequence: SyntheticSequenceParams = SyntheticSequenceParams()

    def __post_init__(self) -> None:
        validate(self, [("motions", len(self.motions) > 0, "non-empty")])


@register("synthetic")
class SyntheticDataset:
    """A few synthetic sequences, one per blob motion (see the module docstring)."""

    Params = SyntheticParams
    group_columns = ("motion",)

    def __init__(self, params: SyntheticParams | None = None, *, seed: int = 0) -> None:
        self.params = params if params is not None else SyntheticParams()
        self.seed = seed

    def sequences(self) -> list[Sequence]:
        from dataclasses import replace

        return [
            SyntheticSequence(
                f"synthetic-{motion}",
                replace(self.params.sequence, motion=motion),
                seed=self.seed * 1000 + i,
            )
            for i, motion in enumerate(self.params.motions)
        ]
