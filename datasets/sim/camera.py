"""Named camera profiles: how a real small camera turns radiance into frames.

A profile replaces the `SensorParams` blur, noise and compression with a full
sensor and pipeline model (`datasets.sim.exposure`); it is opt-in
(``camera_profile = "realistic"`` in ``[dataset.params]``): without one the
simulator renders exactly as before.

Where the values come from (sim README, "Camera profiles, ownship jitter and the
realism check"). ``realistic`` is a typical small
machine-vision or action camera (1/2.8"-1/2.3" CMOS, 2-3 um pixels) recording
H.264/JPEG at daylight exposure:

* read noise 2 DN and shot-noise gain 0.12 DN^2/DN after 8-bit scaling: a sensor
  of about 2-5 e- read noise and ~6,000 e- full well (EMVA 1288 data sheets of
  Sony IMX2xx-class sensors) reaches ~2,100 e- at mid gray, so shot noise alone
  is ~4.6 % of signal before the camera's denoising; after denoising and
  gamma, 3-5 gray levels at mid gray is what such cameras record in flat sky;
* chroma noise: demosaicing spreads each photosite's noise over neighbouring
  pixels of the other colours, leaving a colour component of about half the
  luma noise, spatially correlated over ~1 px;
* exposure 4 ms (1/250 s, a bright-daylight auto exposure): at 108 kt and
  15 frames/s the nearby sea moves several pixels per frame, so it smears by
  a fraction of that;
* lens blur 0.9 px (a small M12 lens at f/2-f/2.8 is not diffraction limited
  at 3 um pixels);
* vignetting ``cos^4``-like falloff of 25 % at the corners (wide small lenses
  lose 20-40 %);
* JPEG quality 85 (a typical intra-frame quality of consumer H.264 at 5-10
  Mbit/s for 640x480, which shows 8x8 block edges in flat regions).

``harsh`` is a cheap camera in poor light (longer 12 ms exposure, more noise,
stronger vignetting, JPEG 50); ``ideal`` is the Unity-like rendering of the
paper: noise-free, only the lens blur, no compression.

* auto-exposure: the gain steers the frame's mean luma to 0.45 (18 % gray in
  linear light, encoded) through a first-order lag of 0.5 s (consumer cameras
  settle in 0.5-2 s; ``harsh``: 1 s), see `datasets.sim.exposure.ae_weights`.

* rolling shutter (``realistic-rs``, the ``realistic`` camera with a CMOS
  rolling shutter): the rows are read out one after the other over
  ``readout_s`` = 25 ms, top first, centred on the frame time (small CMOS
  sensors read a 640x480 window out in 15-33 ms; at 30 frames/s at most the
  frame interval), so each row sees the scene at its own instant
  (`datasets.sim.sequence.SimSequence.exposure_flows`): under a yaw rate ``w``
  a vertical edge leans by ``readout_s w fx`` pixels over the frame height.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from plumbing.params import ParamError, param, validate


@dataclass(frozen=True)
class CameraProfile:
    """A camera's sensor and processing (see the module docstring for values).

    Attributes
    ----------
    name : str
        The profile's name.
    read_noise : float
        Read noise, gray levels RMS (8-bit scale).
    shot_noise : float
        Shot-noise gain: variance in gray levels^2 per gray level of signal.
    chroma_noise : float
        Independent per-channel noise as a fraction of the luma noise's std.
    exposure_s : float
        Exposure time, seconds, centred on the frame time; 0 = instantaneous.
    blur_samples : int
        Most sub-exposure samples of the motion blur (fewer when the image
        moves less than that many pixels during the exposure).
    blur_sigma_px : float
        Gaussian lens blur, pixels.
    vignetting : float
        Fraction of light lost at the image corners (``cos^4`` shape).
    jpeg_quality : int
        JPEG quality 1-100, 0 = no compression.
    ae_lag_s : float
        Auto-exposure time constant, seconds; 0 = a fixed exposure (gain 1).
    ae_target : float
        Mean luma (fraction of full scale) the auto-exposure steers to.
    readout_s : float
        Rolling-shutter readout time, seconds (0-0.1): row ``i`` of ``H`` is
        exposed at ``((i + 0.5) / H - 0.5) readout_s`` after the frame time;
        0 = a global shutter.
    """

    name: str
    read_noise: float = param(0.0, ge=0.0, le=100.0)
    shot_noise: float = param(0.0, ge=0.0, le=10.0)
    chroma_noise: float = param(0.0, ge=0.0, le=4.0)
    exposure_s: float = param(0.0, ge=0.0, le=1.0)
    blur_samples: int = param(8, integer=True, ge=1, le=64)
    blur_sigma_px: float = param(0.7, ge=0.0, le=20.0)
    vignetting: float = param(0.0, ge=0.0, le=0.95)
    jpeg_quality: int = param(0, integer=True, ge=0, le=100)
    ae_lag_s: float = param(0.0, ge=0.0, le=10.0)
    ae_target: float = param(0.45, ge=0.05, le=0.95)
    readout_s: float = param(0.0, ge=0.0, le=0.1)

    def __post_init__(self) -> None:
        validate(self)


_REALISTIC = CameraProfile(
    "realistic",
    read_noise=2.0,
    shot_noise=0.12,
    chroma_noise=0.5,
    exposure_s=0.004,
    blur_sigma_px=0.9,
    vignetting=0.25,
    jpeg_quality=85,
    ae_lag_s=0.5,
)

PROFILES: dict[str, CameraProfile] = {
    "ideal": CameraProfile("ideal"),
    "realistic": _REALISTIC,
    "harsh": CameraProfile(
        "harsh",
        read_noise=4.0,
        shot_noise=0.3,
        chroma_noise=0.8,
        exposure_s=0.012,
        blur_sigma_px=1.2,
        vignetting=0.4,
        jpeg_quality=50,
        ae_lag_s=1.0,
    ),
    # "realistic" with a rolling shutter.
    "realistic-rs": replace(_REALISTIC, name="realistic-rs", readout_s=0.025),
}


def camera_profile(name: str) -> CameraProfile:
    """The named profile.

    Raises
    ------
    ParamError
        For an unknown name, listing the valid ones.
    """
    if name not in PROFILES:
        raise ParamError(
            f"SimParams.camera_profile: must be one of {', '.join(map(repr, PROFILES))} "
            f"('': no profile, the SensorParams rendering), got {name!r}"
        )
    return PROFILES[name]
