"""The simulator's sensor error model: what a real board does wrong, seeded and known.

measured = misalignment · diag(scale) · true + bias + noise  (accelerometer, gyroscope)
measured = soft_iron · true + hard_iron + noise              (magnetometer)
Quantisation and saturation happen in the chip models, at the configured full scale.

    ErrorModel.ideal()            no error at all (`serve --sim-errors none`)
    ErrorModel.noise_only()       light noise, no systematic error (a perfectly calibrated board)
    ErrorModel.typical(seed)      seeded systematic errors (offsets, scale, misalignment, hard and
                                  soft iron, gyro bias and bias walk) with light noise
    ErrorModel.datasheet(seed)    typical(seed)'s systematic errors with noise at datasheet levels:
                                  what `serve --imu sim` carries by default (`--sim-errors typical`)

Ranges (reference/minimu9.md gives sensitivities; its noise and zero-level tables are marked
UNVERIFIED, so the figures below are ST's typical datasheet values, stated here as assumptions):
accelerometer zero-g offset ±60 mg typical (LSM303DLM/DLHC) → 0.05–0.4 m/s²; sensitivity ±3 %;
gyro zero-rate level ±10–25 dps at ±2000 dps full scale on the L3G parts, far less after the
chip's own trim on the boards measured by users, drawn here as 0.2–2 °/s; rate noise density
0.03 dps/√Hz over a ~25 Hz bandwidth → 0.15 °/s RMS per sample; accelerometer noise ~3.5 mg RMS;
magnetometer noise ~3 mgauss RMS; hard iron of a board near a Pi 20–150 mgauss; soft iron ±15 %.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]
I3: Mat3 = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
Z3: Vec3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class AccelErrors:
    bias_m_s2: Vec3 = Z3
    scale: Vec3 = (1.0, 1.0, 1.0)
    misalignment: Mat3 = I3
    noise_m_s2: float = 0.0                 # RMS per sample


@dataclass(frozen=True)
class GyroErrors:
    bias_rad_s: Vec3 = Z3
    scale: Vec3 = (1.0, 1.0, 1.0)
    misalignment: Mat3 = I3
    noise_rad_s: float = 0.0                # RMS per sample
    bias_walk_rad_s_sqrt_s: float = 0.0     # random walk of the bias
    bias_temp_rad_s_per_c: Vec3 = Z3        # bias drift per °C away from 25 °C


@dataclass(frozen=True)
class MagErrors:
    hard_iron_gauss: Vec3 = Z3
    soft_iron: Mat3 = I3                    # symmetric positive-definite
    noise_gauss: float = 0.0


@dataclass(frozen=True)
class ErrorModel:
    accel: AccelErrors = field(default_factory=AccelErrors)
    gyro: GyroErrors = field(default_factory=GyroErrors)
    mag: MagErrors = field(default_factory=MagErrors)

    @staticmethod
    def ideal() -> "ErrorModel":
        return ErrorModel()

    @staticmethod
    def noise_only() -> "ErrorModel":
        """Realistic noise and no systematic error (a perfectly calibrated board)."""
        return ErrorModel(AccelErrors(noise_m_s2=0.025), GyroErrors(noise_rad_s=math.radians(0.03)),
                          MagErrors(noise_gauss=0.003))

    @staticmethod
    def datasheet(seed: int = 0) -> "ErrorModel":
        """typical(seed) with noise at datasheet levels (see the module docstring)."""
        t = ErrorModel.typical(seed)
        return ErrorModel(replace(t.accel, noise_m_s2=0.035), replace(t.gyro, noise_rad_s=math.radians(0.15)),
                          replace(t.mag, noise_gauss=0.003))

    @staticmethod
    def named(name: str, seed: int = 0) -> "ErrorModel":
        """The model `serve --sim-errors NAME` means: "none" (ideal) or "typical" (datasheet(seed))."""
        if name == "none":
            return ErrorModel.ideal()
        if name == "typical":
            return ErrorModel.datasheet(seed)
        raise ValueError(f"unknown simulated error model {name!r}; choose none or typical")

    @staticmethod
    def typical(seed: int = 0) -> "ErrorModel":
        """A plausible uncalibrated MinIMU-9: draws every error from `seed`."""
        rng = np.random.default_rng(seed)

        def small_rotation(max_rad: float) -> Mat3:
            a = rng.uniform(-max_rad, max_rad, 3)
            skew = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
            m = np.eye(3) + skew
            return tuple(tuple(float(x) for x in row) for row in m)  # type: ignore[return-value]

        def vec(lo: float, hi: float) -> Vec3:
            return tuple(float(x) for x in rng.uniform(lo, hi, 3) * rng.choice([-1, 1], 3))  # type: ignore

        s = rng.uniform(-0.4, 0.4, 3)
        soft = np.diag(rng.uniform(0.85, 1.15, 3)) + np.array([[0, s[0], s[1]], [s[0], 0, s[2]], [s[1], s[2], 0]]) * 0.1
        return ErrorModel(
            accel=AccelErrors(bias_m_s2=vec(0.05, 0.4), scale=tuple(float(x) for x in rng.uniform(0.97, 1.03, 3)),
                              misalignment=small_rotation(0.01), noise_m_s2=0.025),
            gyro=GyroErrors(bias_rad_s=vec(math.radians(0.2), math.radians(2.0)),
                            noise_rad_s=math.radians(0.03), bias_walk_rad_s_sqrt_s=math.radians(0.002)),
            mag=MagErrors(hard_iron_gauss=vec(0.02, 0.15),
                          soft_iron=tuple(tuple(float(x) for x in row) for row in soft),  # type: ignore
                          noise_gauss=0.003),
        )
