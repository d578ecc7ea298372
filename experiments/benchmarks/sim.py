"""``bench sim``: frames per second of the flight simulator, per environment.

Each of the four environments (ocean and mountains, clear and with clouds)
renders a run of consecutive frames of its head-on encounter (the intruder in
view, so the whole pipeline runs: surface, clouds, intruder, sensor) at 640x480
and 1280x720, on one core. The scene (textures, per-pixel geometry) is built
before timing: it is shared by the nine encounters of an environment, so its
cost per frame over a run is small; its build time is reported apart.

``flow_ratio`` divides the frame time by that of one reference Farneback call
(`experiments.benchmarks.detectors.time_flow`, the paper detector's own flow) on two of the rendered
frames, measured in the same run: the machine's speed cancels out of it, which
matters on shared machines whose speed varies by a factor of two.

At 640x480 each environment is also rendered with the ``realistic`` camera
profile (motion blur, vignetting, chroma noise, JPEG 85,
auto-exposure), column ``camera`` (``-`` is the default `SensorParams`
rendering); ``realistic-rs`` adds its 25 ms rolling shutter.

Column ``ownship``: ``level`` is the paper's straight and level flight; at
640x480 without a profile each environment is also rendered with the ownship
flying S-turns while climbing (``weave-left+climb`` of
`datasets.sim.params.NONE_MANOEUVRES`), whose every frame has its own heading,
height and bank (per-frame view state).
"""

from __future__ import annotations

import time

from datasets.sim import SimParams, SimSequence
from datasets.sim.params import NONE_MANOEUVRES
from experiments.bench import BenchOptions, Row, benchmark
from experiments.benchmarks.detectors import time_flow
from plumbing.params import make_params

SIZES: tuple[tuple[int, int], ...] = ((640, 480), (1280, 720))
#: Camera profiles timed per size ("" = no profile).
PROFILES: dict[tuple[int, int], tuple[str, ...]] = {
    (640, 480): ("", "realistic", "realistic-rs"),
    (1280, 720): ("",),
}
#: The manoeuvre timed at 640x480 (column ``ownship``).
MANOEUVRE = "weave-left+climb"
ENVIRONMENTS: tuple[tuple[str, str], ...] = (
    ("ocean", "no"),
    ("ocean", "yes"),
    ("mountains", "no"),
    ("mountains", "yes"),
)


@benchmark("sim", "frames per second of the flight simulator per environment and image size")
def bench_sim(options: BenchOptions) -> list[Row]:
    n_frames = 3 if options.quick else 30
    repeat = 1 if options.quick else options.repeat
    rows: list[Row] = []
    runs = [(size, profile, "level") for size in SIZES for profile in PROFILES[size]]
    runs.append(((640, 480), "", MANOEUVRE))
    for (width, height), profile, ownship in runs:
        table = {"camera": {"width": width, "height": height}, "camera_profile": profile}
        if ownship != "level":
            table["ownship"] = NONE_MANOEUVRES[ownship]
        params = make_params(SimParams, table, "bench")
        for environment, clouds in ENVIRONMENTS:
            seq = SimSequence(params, environment, clouds, "head-on", "lower")
            start = time.perf_counter()
            seq.render(0)  # builds the scene
            build_s = time.perf_counter() - start
            first = seq.n_frames // 2
            # The frame before the timed run: an auto-exposing profile meters its
            # history once (frames streamed in order need no more).
            seq.render(first - 1)
            best = flow = float("inf")
            for _ in range(repeat):
                start = time.perf_counter()
                for k in range(first, first + n_frames):
                    image = seq.render(k).image
                best = min(best, (time.perf_counter() - start) / n_frames)
                flow = min(flow, time_flow([seq.render(0), seq.render(1)]))
            del image
            rows.append(
                {
                    "environment": f"{environment}-{'clouds' if clouds == 'yes' else 'clear'}",
                    "size": f"{width}x{height}",
                    "camera": profile or "-",
                    "ownship": ownship,
                    "frames_per_s": 1.0 / best,
                    "ms_per_frame": 1e3 * best,
                    "flow_ratio": best / flow,
                    "scene_build_s": build_s,
                }
            )
    return rows
