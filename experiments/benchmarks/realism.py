"""``bench realism``: the simulator's frames against real footage.

The statistics of `datasets.sim.realism` (flat-patch noise per brightness,
10-90 % edge width, 8x8 blockiness, temporal noise correlation) measured on
the three bundled Halmstad clips (H.264, 640x512) and on rendered frames at
640x480 of three environments, without a camera profile (``-``) and with each
named profile, and with the ``realistic`` profile recorded through x264 at
the real clips' low bit rate (PyAV). Rendered with config seed 1 (seed 0 is
the test split). Each
source contributes consecutive frame pairs spread over its length; the rows
``real min`` / ``real max`` give the real clips' range of each statistic.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from datasets.halmstad import HalmstadDataset, HalmstadParams
from datasets.sim import SimParams, SimSequence
from datasets.sim.camera import PROFILES
from datasets.sim.realism import frame_statistics, h264_roundtrip
from experiments.bench import BenchOptions, Row, benchmark
from plumbing.params import make_params

BUNDLED = Path(__file__).resolve().parents[2] / "datasets" / "data" / "halmstad"
#: Bit rate of the low-rate video recording the Halmstad clips went through
#: (their files hold 60-160 kbit/s at 640x512, 30 frames/s).
H264_BITRATE = 150_000
#: Rendered environments (environment, clouds, scenario).
SIM_SOURCES: tuple[tuple[str, str, str], ...] = (
    ("ocean", "no", "head-on"),
    ("ocean", "yes", "crossing"),
    ("mountains", "no", "head-on"),
)


def _pairs(n_frames: int, n_pairs: int) -> list[int]:
    """First frames of ``n_pairs`` consecutive pairs spread over a sequence."""
    return sorted({int(k) for k in np.linspace(0, n_frames - 2, n_pairs)})


def _real_rows(n_pairs: int) -> list[Row]:
    rows = []
    for seq in HalmstadDataset(HalmstadParams(root=str(BUNDLED))).sequences():
        frames = [f.image for f in seq.frames()]
        picked = []
        for k in _pairs(len(frames), n_pairs):
            picked += [frames[k], frames[k + 1]]
        rows.append({"source": f"real {seq.id}", "camera": "H.264", **frame_statistics(picked)})
    return rows


def _sim_rows(n_pairs: int) -> list[Row]:
    rows = []
    for profile in ("", *PROFILES):
        params = make_params(SimParams, {"camera_profile": profile}, "bench realism")
        for env, clouds, scenario in SIM_SOURCES:
            seq = SimSequence(params, env, clouds, scenario, "same", seed=1)
            picked = []
            for k in _pairs(seq.n_frames, n_pairs):
                picked += [seq.render(k).image, seq.render(k + 1).image]
            sky = "clouds" if clouds == "yes" else "clear"
            rows.append(
                {
                    "source": f"sim {env}-{sky}-{scenario}",
                    "camera": profile or "-",
                    **frame_statistics(picked),
                }
            )
    return rows


def _h264_rows(n_pairs: int) -> list[Row]:
    """The realistic profile's frames recorded like the real clips: a run of
    consecutive frames through x264 at `H264_BITRATE`, pairs from its second
    half (after the first key frame's start-up)."""
    rows = []
    params = make_params(SimParams, {"camera_profile": "realistic"}, "bench realism")
    run = 4 * n_pairs
    for env, clouds, scenario in SIM_SOURCES:
        seq = SimSequence(params, env, clouds, scenario, "same", seed=1)
        first = max(seq.n_frames // 2 - run // 2, 0)
        frames = [seq.render(k).image for k in range(first, min(first + run, seq.n_frames))]
        coded = h264_roundtrip(frames, seq.camera.fps, H264_BITRATE)
        sky = "clouds" if clouds == "yes" else "clear"
        rows.append(
            {
                "source": f"sim {env}-{sky}-{scenario}",
                "camera": f"realistic+h264-{H264_BITRATE // 1000}k",
                **frame_statistics(coded[len(coded) // 2 :]),
            }
        )
    return rows


@benchmark("realism", "noise, edge width, blockiness, temporal correlation: sim vs real clips")
def bench_realism(options: BenchOptions) -> list[Row]:
    n_pairs = 2 if options.quick else 6
    real = _real_rows(n_pairs)
    stats = [k for k in real[0] if k not in ("source", "camera")]
    span = []
    for label, fn in (("real min", np.nanmin), ("real max", np.nanmax)):
        values = {}
        for k in stats:
            column = np.array([r[k] for r in real], float)
            values[k] = float(fn(column)) if np.isfinite(column).any() else float("nan")
        span.append({"source": label, "camera": "H.264", **values})
    return real + span + _sim_rows(n_pairs) + _h264_rows(n_pairs)
