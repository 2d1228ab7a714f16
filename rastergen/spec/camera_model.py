"""``render.camera_model`` and ``render.output``: the camera (sensor) model applied to
the RGB image, and how the image is encoded.

Every numeric setting takes a fixed value or a ``[min, max]`` range, drawn uniformly
per frame from the frame's own seed stream (``rastergen.render.camera_model``)::

    render:
      camera_model:
        exposure: {mode: auto, key: 0.18, ev: [-0.3, 0.3]}
        white_balance: {gain_r: [0.9, 1.1], gain_b: [0.9, 1.1]}
        vignetting: {strength: [0.5, 1.0]}
        chromatic_aberration: {lateral_px: [0.0, 1.5]}
        motion_blur: {speed_m_s: 3.0, exposure_s: [0.001, 0.004]}
        defocus: {f_number: 2.8}
        noise: {full_well_e: [6000, 20000], read_noise_e: [2, 5]}
      output: {format: jpg, jpeg_quality: [80, 95]}

``camera_model: null`` (the default) leaves the image exactly as the backend renders
it; a section left out (``motion_blur``, ``defocus``, ``noise``: null) or at its
neutral default (EV 0, gains 1, strength 0, 0 px) does nothing. The model is
documented in ``docs/camera_model.md``.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from rastergen.spec.building import FieldProblem, SpecModel

#: a fixed value or a [min, max] range drawn uniformly per frame
Draw = float | Annotated[list[float], Field(min_length=2, max_length=2)]
IntDraw = int | Annotated[list[int], Field(min_length=2, max_length=2)]


def check_draw(
    name: str, value: Draw | list[int] | None, lo: float, hi: float, lo_open: bool = False
) -> None:
    """``value`` (a number or [min, max]) lies in [lo, hi] (``lo_open``: (lo, hi]) and a
    range has min <= max; else ``FieldProblem`` naming ``name``."""
    if value is None:
        return
    ends = value if isinstance(value, list) else [value]
    allowed = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]"
    for v in ends:
        if not (v > lo if lo_open else v >= lo) or not v <= hi:
            raise FieldProblem(
                name,
                f"{value}: outside {allowed}; allowed: a number in {allowed}"
                " or a [min, max] range inside it",
            )
    if isinstance(value, list) and value[0] > value[1]:
        raise FieldProblem(
            name, f"{value}: min {value[0]:g} > max {value[1]:g}; allowed: min <= max"
        )


class ExposureSpec(SpecModel):
    """Manual: the image is scaled by ``2**ev`` on top of ``render.exposure``. Auto: the
    metered luminance is brought to ``key`` (clamped to [ev_min, ev_max]), then ``ev``
    is added as exposure compensation."""

    mode: Literal["manual", "auto"] = Field("manual", description="manual EV or auto exposure")
    ev: Draw = Field(0.0, description="manual: EV offset; auto: exposure compensation (EV)")
    key: Draw = Field(0.18, description="auto: the linear value the metered luminance gets")
    metering: Literal["mean_log", "percentile"] = Field(
        "mean_log", description="auto: geometric-mean luminance, or a luminance percentile"
    )
    percentile: float = Field(50.0, ge=1, le=99.9, description="auto, percentile metering")
    ev_min: float = Field(-4.0, ge=-16, le=16, description="auto: lowest EV change")
    ev_max: float = Field(4.0, ge=-16, le=16, description="auto: highest EV change")

    @model_validator(mode="after")
    def _check(self) -> ExposureSpec:
        check_draw("ev", self.ev, -16, 16)
        check_draw("key", self.key, 0, 1, lo_open=True)
        if self.ev_min > self.ev_max:
            raise FieldProblem("ev_min", f"{self.ev_min} > ev_max {self.ev_max}; allowed: <=")
        return self


class WhiteBalanceSpec(SpecModel):
    """A white-balance mismatch with the scene's light: per-channel gains the camera
    applies (green 1) and/or the colour temperature it assumes. The render's white is
    the Planckian white of 6504 K; a camera that assumes a lower temperature (warmer
    light) than that boosts blue and cuts red. Consumer UAV cameras' auto white balance
    is off by a few per cent (gains [0.9, 1.1], or some hundred kelvin)."""

    gain_r: Draw = Field(1.0, description="red gain")
    gain_b: Draw = Field(1.0, description="blue gain")
    temperature_k: Draw | None = Field(
        None, description="colour temperature the camera corrects for; null: none"
    )

    @model_validator(mode="after")
    def _check(self) -> WhiteBalanceSpec:
        check_draw("gain_r", self.gain_r, 0, 4, lo_open=True)
        check_draw("gain_b", self.gain_b, 0, 4, lo_open=True)
        check_draw("temperature_k", self.temperature_k, 1667, 25000)
        return self


class VignettingSpec(SpecModel):
    """Natural (cos^4) fall-off: V = 1 - strength (1 - cos^4 theta), theta the angle of a
    pixel's ray to the optical axis (from K)."""

    strength: Draw = Field(0.0, description="0: none; 1: the full cos^4 law")

    @model_validator(mode="after")
    def _check(self) -> VignettingSpec:
        check_draw("strength", self.strength, 0, 1)
        return self


class ChromaticAberrationSpec(SpecModel):
    """Lateral CA: red scaled by (1 + k), blue by (1 - k) about the principal point, k
    such that red moves ``lateral_px`` outwards at the farthest image corner."""

    lateral_px: Draw = Field(0.0, description="red / blue shift at the corner, px")

    @model_validator(mode="after")
    def _check(self) -> ChromaticAberrationSpec:
        check_draw("lateral_px", self.lateral_px, -20, 20)
        return self


class MotionBlurSpec(SpecModel):
    """Linear blur along the image motion of the camera flying towards the next view at
    ``speed_m_s`` during ``exposure_s``: length speed x exposure / GSD per pixel (GSD from
    its depth and the focal length). Defaults: ``FlightSpec``'s (the sweep's flight
    model). Ground views (plan kind ``ground``) are taken standing: no blur."""

    # FlightSpec's defaults (spec.sweep imports spec.render: not imported here; a test
    # keeps them equal)
    speed_m_s: Draw = Field(3.0, description="flight speed at the photo")
    exposure_s: Draw = Field(0.002, description="shutter time")

    @model_validator(mode="after")
    def _check(self) -> MotionBlurSpec:
        check_draw("speed_m_s", self.speed_m_s, 0, 30)
        check_draw("exposure_s", self.exposure_s, 0, 10)
        return self


class DefocusSpec(SpecModel):
    """Thin-lens defocus from the depth pass: circle of confusion
    c = (f / N) f_px |Z - Z_f| / (Z (Z_f - f)) pixels (the sky at infinity)."""

    f_number: Draw = Field(2.8, description="aperture f-number N")
    focus_m: Draw | None = Field(None, description="focus distance; null: the centre pixel's depth")
    focal_mm: float = Field(3.61, gt=0, le=2000, description="the lens's focal length f")
    max_px: float = Field(24.0, gt=0, le=128, description="largest blur radius drawn (px)")

    @model_validator(mode="after")
    def _check(self) -> DefocusSpec:
        check_draw("f_number", self.f_number, 0.5, 64)
        check_draw("focus_m", self.focus_m, 0, 1e5, lo_open=True)
        return self


class NoiseSpec(SpecModel):
    """Poisson-Gaussian sensor noise in linear space, before white balance and the tone
    curve: linear 1.0 (after exposure) collects ``full_well_e`` electrons; read noise is
    Gaussian with ``read_noise_e`` electrons rms."""

    full_well_e: Draw = Field(10000.0, description="electrons at linear 1.0")
    read_noise_e: Draw = Field(3.0, description="read noise, electrons rms")

    @model_validator(mode="after")
    def _check(self) -> NoiseSpec:
        check_draw("full_well_e", self.full_well_e, 1, 1e7)
        check_draw("read_noise_e", self.read_noise_e, 0, 1e4)
        return self


class CameraModelSpec(SpecModel):
    """The camera model; a section at null is off (see the module docstring)."""

    exposure: ExposureSpec = ExposureSpec()
    white_balance: WhiteBalanceSpec = WhiteBalanceSpec()
    vignetting: VignettingSpec = VignettingSpec()
    chromatic_aberration: ChromaticAberrationSpec = ChromaticAberrationSpec()
    motion_blur: MotionBlurSpec | None = None
    defocus: DefocusSpec | None = None
    noise: NoiseSpec | None = None


class OutputSpec(SpecModel):
    """How the RGB image is written: PNG (lossless) or JPEG at ``jpeg_quality``."""

    format: Literal["png", "jpg"] = Field("png", description="RGB file format")
    jpeg_quality: IntDraw = Field(95, description="jpg: quality 1-100 (or a [min, max] range)")

    @model_validator(mode="after")
    def _check(self) -> OutputSpec:
        check_draw("jpeg_quality", self.jpeg_quality, 1, 100)
        return self
