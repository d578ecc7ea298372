"""`InMemorySequence`: a sequence over images already in memory.

For tests, examples and short clips a user builds in code. Real datasets stream
their frames from disk or render them; this one holds them, so keep it small.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from collections.abc import Sequence as SequenceABC

import numpy as np
import pandas as pd

from datasets.model import Camera, Frame, Ownship, Sequence, validate_sequence_id
from datasets.truth import empty_truth, validate_truth


class InMemorySequence(Sequence):
    """A `Sequence` over a list of BGR images.

    Parameters
    ----------
    id : str
        Sequence id.
    camera : Camera
        Intrinsics and frame rate; every image must be ``camera.shape``.
    images : sequence of (H, W, 3) uint8 ndarray
        The frames, in order.
    truth : DataFrame, optional
        Ground truth in the layout of `datasets.truth`; empty by default.
    meta : mapping of str to str, optional
        Descriptive fields.
    ownship : sequence of Ownship, optional
        Navigation data per frame.

    Examples
    --------
    >>> import numpy as np
    >>> cam = Camera.from_fov(64, 48, 50.0, 15.0)
    >>> seq = InMemorySequence("demo", cam, [np.zeros((48, 64, 3), np.uint8)] * 3)
    >>> [f.index for f in seq.frames()], seq.n_frames
    ([0, 1, 2], 3)
    """

    def __init__(
        self,
        id: str,
        camera: Camera,
        images: SequenceABC[np.ndarray],
        truth: pd.DataFrame | None = None,
        meta: Mapping[str, str] | None = None,
        ownship: SequenceABC[Ownship] | None = None,
    ) -> None:
        self.id = validate_sequence_id(id)
        self.camera = camera
        self.meta = {str(k): str(v) for k, v in (meta or {}).items()}
        for i, image in enumerate(images):
            if image.shape != camera.shape:
                raise ValueError(
                    f"sequence {id!r}: frame {i} has shape {image.shape}, camera expects "
                    f"{camera.shape}"
                )
        if ownship is not None and len(ownship) != len(images):
            raise ValueError(
                f"sequence {id!r}: {len(ownship)} ownship states for {len(images)} frames"
            )
        self._images = list(images)
        self._ownship = list(ownship) if ownship is not None else None
        self._truth = truth if truth is not None else empty_truth()
        validate_truth(self._truth, f"sequence {id!r}")
        self.n_frames = len(self._images)

    def frames(self) -> Iterator[Frame]:
        for i, image in enumerate(self._images):
            own = self._ownship[i] if self._ownship is not None else None
            yield Frame(index=i, t=i / self.camera.fps, image=image, ownship=own)

    def truth(self) -> pd.DataFrame:
        return self._truth.copy()
