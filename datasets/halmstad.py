"""`halmstad`: visible-light clips of the Halmstad drone-detection dataset.

Svanström, Alonso-Fernandez and Englund (2021), "A Dataset for Multi-Sensor Drone
Detection", Data in Brief (CC0; DOI 10.5281/zenodo.5500576). The dataset has 285
visible-light clips ``V_<LABEL>_<NNN>.mp4`` (640x512, 30 fps) of airplanes,
helicopters, drones and birds, filmed from the ground by a camera on a pan/tilt
mount, with per-frame boxes. Nine clips are bundled in ``datasets/data/halmstad/``
(see the README there), the default ``root``, in two splits (``split``):

- ``test``: the three airplane clips bundled first (`TEST_CLIPS`), the ones every
  earlier report was made on; reported on, never tuned on;
- ``validation``: four airplane clips, a bird clip and a helicopter clip
  (`VALIDATION_CLIPS`), for tuning and for false alarms on real backgrounds.

Layout read
    ``root/V_<LABEL>_<NNN>.mp4`` and, in ``labels_root`` (default: ``root``),
    ``V_<LABEL>_<NNN>_LABELS.csv`` in the form ``frame,label,x,y,width,height``
    (frame from 0, MATLAB box coordinates; `datasets.labels.read_halmstad_csv`).
    Infrared (``IR_*``) clips are not read.

Labels
    ``<LABEL>`` in the file name and the ``label`` column are one of AIRPLANE,
    HELICOPTER, DRONE, BIRD, mapped to ``meta["label"]`` ``airplane``,
    ``helicopter``, ``drone``, ``bird``. A clip whose name has another label is
    skipped with a `DataWarning`; label rows with another label are dropped with a
    `DataWarning` (every row of the four classes is a target, whichever the clip's
    class: a bird in a drone clip is still an airborne object).

The ``.mat`` form
    The dataset's own labels are MATLAB Video Labeler ``groundTruth`` objects
    (MCOS class instances). ``scipy.io.loadmat`` returns only an opaque
    ``__function_workspace__`` blob for them, not the boxes. Readers that decode
    MCOS exist (``mat-io``, ``mcos-decoder``) but none is a dependency of airprox
    and there is no real ``.mat`` file here to test one against, so the ``.mat``
    form is not read: convert the labels to CSV (the bundled CSVs are such a
    conversion, from the fork NickStassen/Drone-detection-dataset, folder
    ``output_V/``). A clip with only a ``.mat`` label file is skipped with a
    `DataWarning` saying so.

Camera
    The clips come from a zooming camcorder whose focal length per clip is not
    given, so the `Camera` is nominal (``hfov_deg``, default 60 degrees); no
    ranges or times to collision are known (``range_m``, ``ttc_s`` NaN).
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import pandas as pd

from datasets.decoding import probe_video
from datasets.labels import read_halmstad_csv
from datasets.model import Camera, DataWarning, Sequence
from datasets.registry import register
from datasets.video import VideoFileSequence
from plumbing.params import param, validate

#: Halmstad label (file names and label column) to ``meta["label"]``.
LABELS: dict[str, str] = {
    "AIRPLANE": "airplane",
    "HELICOPTER": "helicopter",
    "DRONE": "drone",
    "BIRD": "bird",
}

#: Where the bundled clips are, relative to the checkout.
BUNDLED_ROOT = "datasets/data/halmstad"

#: The bundled test split: the three airplane clips of the first reports.
TEST_CLIPS: tuple[str, ...] = ("V_AIRPLANE_001", "V_AIRPLANE_004", "V_AIRPLANE_006")
#: The bundled validation split (shared/data/halmstad-validation): four airplane
#: clips, a bird clip and a helicopter clip.
VALIDATION_CLIPS: tuple[str, ...] = (
    "V_AIRPLANE_010",
    "V_AIRPLANE_021",
    "V_AIRPLANE_030",
    "V_AIRPLANE_044",
    "V_BIRD_010",
    "V_HELICOPTER_010",
)
#: Named splits of the bundled clips.
SPLITS: dict[str, tuple[str, ...]] = {"test": TEST_CLIPS, "validation": VALIDATION_CLIPS}

_CLIP = re.compile(r"V_([A-Z]+)_(\d+)")


class HalmstadSequence(VideoFileSequence):
    """A Halmstad clip: a video file with its ``_LABELS.csv``; unknown labels dropped."""

    def load_labels(self) -> pd.DataFrame:
        labels = read_halmstad_csv(self.label_path)
        known = labels["label"].isin(list(LABELS)).to_numpy()
        if not known.all():
            others = sorted(set(labels.loc[~known, "label"]))
            first = int(labels.loc[~known, "frame"].iloc[0])
            warnings.warn(
                f"label file {self.label_path!r}: {int((~known).sum())} rows have labels "
                f"{others} (first in frame {first}), not one of {', '.join(LABELS)}; they are "
                "dropped",
                DataWarning,
                stacklevel=2,
            )
            labels = labels[known]
            # Renumber the targets of each frame among the rows kept.
            labels = labels.assign(
                target=labels.groupby("frame").cumcount().to_numpy(dtype=np.int64)
            )
        return labels.reset_index(drop=True)


@dataclass(frozen=True)
class HalmstadParams:
    """Parameters of the `halmstad` dataset.

    Attributes
    ----------
    root : str
        Folder of the ``V_*.mp4`` clips. Default: the bundled clips
        (``datasets/data/halmstad``, relative to the working directory: airprox is
        run from its checkout).
    labels_root : str
        Folder of the ``*_LABELS.csv`` files; ``""`` (default) is ``root``.
    labels : tuple of str
        Classes of clips to read, from AIRPLANE, HELICOPTER, DRONE, BIRD (default:
        all four).
    clips : tuple of str
        Clip names to read (``"V_AIRPLANE_001"``); empty (default): see ``split``.
    split : {"auto", "test", "validation", "all"}
        Which clips of ``root`` to read. ``"test"`` and ``"validation"`` are the
        bundled splits (`TEST_CLIPS`, `VALIDATION_CLIPS`; every one must be in
        ``root``), ``"all"`` every clip of ``root`` (or those of ``clips``).
        ``"auto"`` (default) keeps the behaviour from before the validation clips
        were bundled: ``clips`` if given, else the test split when ``root`` is the
        bundled folder (its three original clips), else every clip of ``root``.
        A named split cannot be combined with ``clips``.
    hfov_deg : float
        Horizontal field of view of the nominal camera, degrees (default 60: the
        true one varies with the zoom and is not given).
    max_bad_frames : int
        Consecutive unreadable frames that end a clip (default 5).
    """

    root: str = BUNDLED_ROOT
    labels_root: str = ""
    labels: tuple[str, ...] = param(tuple(LABELS), choices=tuple(LABELS), each=True)
    clips: tuple[str, ...] = ()
    split: Literal["auto", "test", "validation", "all"] = param(
        "auto", choices=("auto", "all", *SPLITS)
    )
    hfov_deg: float = param(60.0, gt=0, lt=180)
    max_bad_frames: int = param(5, integer=True, ge=1)

    def __post_init__(self) -> None:
        validate(
            self,
            [
                ("labels", len(self.labels) > 0, "non-empty"),
                (
                    "clips",
                    lambda: not (self.split in SPLITS and self.clips),
                    f"empty with split = {self.split!r} (give either clips or a named split)",
                ),
            ],
        )


@register("halmstad")
class HalmstadDataset:
    """The visible-light clips of the Halmstad dataset in ``root`` (module docstring)."""

    Params = HalmstadParams
    group_columns = ("label", "clip")

    # No ``seed``: recorded footage is the same whatever the seed, and saying so
    # lets `tune` refuse validation and test splits that would share clips.
    def __init__(self, params: HalmstadParams | None = None) -> None:
        self.params = params if params is not None else HalmstadParams()

    def selected_clips(self) -> tuple[str, ...]:
        """The clip names ``split`` and ``clips`` select; empty for every clip of ``root``."""
        p = self.params
        if p.split in SPLITS:
            return SPLITS[p.split]
        if p.clips or p.split == "all":
            return p.clips
        # The bundled folder beside this module, wherever airprox is run from.
        bundled = (Path(__file__).parent / "data" / "halmstad").resolve()
        return TEST_CLIPS if Path(p.root).resolve() == bundled else ()

    def sequences(self) -> list[Sequence]:
        """One sequence per clip with a CSV label file, sorted by clip name.

        Raises
        ------
        ValueError
            ``root`` does not exist, a selected clip name is not there, a video
            cannot be opened, or no clip with labels is found.
        """
        p = self.params
        root = Path(p.root)
        labels_root = Path(p.labels_root) if p.labels_root else root
        if not root.is_dir():
            raise ValueError(f"dataset 'halmstad': root folder {p.root!r} does not exist")
        videos = {v.stem: v for v in root.glob("V_*.mp4")}
        chosen = self.selected_clips()
        missing = [c for c in chosen if c not in videos]
        if missing:
            which = f"split {p.split!r}: " if p.split in SPLITS else ""
            raise ValueError(
                f"dataset 'halmstad': {which}clips {missing} are not in {p.root!r}; found "
                f"{', '.join(sorted(videos)) or 'no V_*.mp4 clips'}"
            )
        sequences: list[Sequence] = []
        mat_only: list[str] = []
        for name in sorted(videos):
            match = _CLIP.fullmatch(name)
            if match is None or match.group(1) not in LABELS:
                warnings.warn(
                    f"dataset 'halmstad': clip {str(videos[name])!r} is not named "
                    f"V_<LABEL>_<NNN> with LABEL one of {', '.join(LABELS)}; it is skipped",
                    DataWarning,
                    stacklevel=2,
                )
                continue
            if match.group(1) not in p.labels or (chosen and name not in chosen):
                continue
            csv_path = labels_root / f"{name}_LABELS.csv"
            if not csv_path.is_file():
                mat = labels_root / f"{name}_LABELS.mat"
                if mat.is_file():
                    mat_only.append(name)
                    reason = (
                        f"has only the MATLAB label file {str(mat)!r}, which airprox does not "
                        "read (MATLAB groundTruth objects; convert it to CSV, see "
                        "datasets/halmstad.py)"
                    )
                else:
                    reason = f"has no label file {str(csv_path)!r}"
                warnings.warn(
                    f"dataset 'halmstad': clip {name} {reason}; it is skipped",
                    DataWarning,
                    stacklevel=2,
                )
                continue
            info = probe_video(videos[name])
            if info.fps <= 0:
                raise ValueError(f"video {str(videos[name])!r} reports no frame rate")
            sequences.append(
                HalmstadSequence(
                    name,
                    str(videos[name]),
                    Camera.from_fov(info.width, info.height, p.hfov_deg, info.fps),
                    info.n_frames,
                    {"source": "halmstad", "clip": name, "label": LABELS[match.group(1)]},
                    label_path=str(csv_path),
                    label_format="halmstad",
                    max_bad_frames=p.max_bad_frames,
                )
            )
        if not sequences:
            hint = (
                f" ({len(mat_only)} clips have only .mat labels: convert them to CSV)"
                if mat_only
                else ""
            )
            raise ValueError(
                f"dataset 'halmstad': no V_*.mp4 clip with a _LABELS.csv file of the classes "
                f"{', '.join(p.labels)} in {p.root!r}{hint}"
            )
        return sequences
