"""Parameters ⇄ the sensor side: calibration models and filter settings, a pure mapping.

`params` must not import `ahrs` and `ahrs` must not import `params` (STYLE §4.1), so the mapping
between parameter values and `ahrs` objects lives here: `sensor_models(values)`,
`filter_spec(values)` / `build_filter(values)`, and back from results: `accel_values`,
`mag_values`, `gyro_values`, `trim_values` (name -> number). Keeping a running unit in step with
the registry is `mavlink.unit.live`'s job.

Parameter layouts are ArduPilot's (reference mavlink.md §5.6, params/table.py):
- accel a = M·(a_raw − INS_ACCOFFS), M = [[SCAL_X, XY, XZ], [YX, SCAL_Y, YZ], [ZX, ZY, SCAL_Z]];
  the model's form is a = M·a_raw + b, so b = −M·INS_ACCOFFS and INS_ACCOFFS = −M⁻¹·b.
- compass m = S·(m_raw + COMPASS_OFS/1000) with OFS in mgauss; the model's is S·(m_raw − o),
  so o = −COMPASS_OFS/1000 gauss.
- gyro w = w_raw − INS_GYROFFS (eq. 7), per-axis threshold CAL_GYR_TH (eq. 8).
"""
from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from ahrs.calibration.models import AccelModel, GyroModel, MagModel, SensorModels
from ahrs.fusion import make_filter
from params.registry import Registry
from params.table import CALIBRATION_RESULTS

AXES = "XYZ"
FILTERS = {0: "paper", 1: "quaternion"}           # AHRS_FILTER values (params/table.py)
GYRO_TH_OFF, GYRO_TH_ON, GYRO_TH_PAPER_ONLY = 0, 1, 2
# Filter settings field <- parameter (bools from 0/1 INT parameters).
PAPER_PARAMS = {"p1": "AHRS_CF_P1", "p1_azimuth": "AHRS_CF_P1_AZ", "tilt_compensation": "AHRS_CF_TILT"}
QUATERNION_PARAMS = {"tau_accel_s": "AHRS_QF_TAU_ACC", "tau_mag_s": "AHRS_QF_TAU_MAG",
                     "tau_bias_s": "AHRS_QF_TAU_BIAS", "bias_max_rad_s": "AHRS_QF_BIAS_MAX",
                     "mag_rejection": "AHRS_QF_MAG_REJ", "hard_iron": "AHRS_QF_HI_LEARN",
                     "mag_attached": "AHRS_QF_MAG_ATT"}
FILTER_PARAMS = {"paper": PAPER_PARAMS, "quaternion": QUATERNION_PARAMS}
BOOL_FIELDS = {"tilt_compensation", "mag_rejection", "drift_threshold", "hard_iron", "mag_attached"}

ACC_OFFDIAG = ("XY", "XZ", "YX", "YZ", "ZX", "ZY")


def _v(values: Mapping[str, float], prefix: str) -> tuple[float, float, float]:
    return tuple(float(values[f"{prefix}_{a}"]) for a in AXES)  # type: ignore[return-value]


def _values(source: Registry | Mapping[str, float]) -> Mapping[str, float]:
    return source.values() if isinstance(source, Registry) else source


# -- parameters -> models and filter ---------------------------------------------------------------
def accel_matrix(values: Mapping[str, float]) -> np.ndarray:
    m = np.diag(_v(values, "INS_ACCSCAL"))
    for rc in ACC_OFFDIAG:
        m[AXES.index(rc[0]), AXES.index(rc[1])] = values[f"CAL_ACC_{rc}"]
    return m


def accel_model(values: Mapping[str, float]) -> AccelModel:
    m = accel_matrix(values)
    b = -m @ np.asarray(_v(values, "INS_ACCOFFS"))
    return AccelModel(tuple(tuple(float(x) for x in row) for row in m),  # type: ignore[arg-type]
                      tuple(float(x) for x in b))  # type: ignore[arg-type]


def mag_model(values: Mapping[str, float]) -> MagModel:
    d, o = _v(values, "COMPASS_DIA"), _v(values, "COMPASS_ODI")
    soft = ((d[0], o[0], o[1]), (o[0], d[1], o[2]), (o[1], o[2], d[2]))
    return MagModel(tuple(-1e-3 * x for x in _v(values, "COMPASS_OFS")), soft)  # type: ignore[arg-type]


def filter_name(values: Mapping[str, float]) -> str:
    return FILTERS[int(values["AHRS_FILTER"])]


def gyro_threshold_in_model(values: Mapping[str, float]) -> bool:
    """Eq. 8 is applied once: by the paper filter itself when it runs, else by the GyroModel."""
    mode = int(values["AHRS_GYRO_TH"])
    return mode == GYRO_TH_ON and filter_name(values) != "paper"


def gyro_model(values: Mapping[str, float]) -> GyroModel:
    return GyroModel(_v(values, "INS_GYROFFS"), _v(values, "CAL_GYR_TH"), gyro_threshold_in_model(values))


def sensor_models(source: Registry | Mapping[str, float]) -> SensorModels:
    values = _values(source)
    return SensorModels(accel_model(values), mag_model(values), gyro_model(values))


def filter_spec(source: Registry | Mapping[str, float]) -> tuple[str, dict[str, Any]]:
    """(filter name, keyword settings for ahrs.fusion.make_filter)."""
    values = _values(source)
    name = filter_name(values)
    settings: dict[str, Any] = {}
    for fld, pname in FILTER_PARAMS[name].items():
        settings[fld] = bool(values[pname]) if fld in BOOL_FIELDS else float(values[pname])
    if name == "paper":
        mode = int(values["AHRS_GYRO_TH"])
        settings["drift_threshold"] = mode in (GYRO_TH_ON, GYRO_TH_PAPER_ONLY)
        for axis, th in zip("xyz", _v(values, "CAL_GYR_TH")):
            settings[f"drift_th_{axis}_rad_s"] = th
    return name, settings


def lead(source: Registry | Mapping[str, float]) -> bool:
    """AHRS_QF_LEAD: whether the filter makes up the gyro chip's filter delay."""
    return bool(_values(source)["AHRS_QF_LEAD"])


def build_filter(source: Registry | Mapping[str, float]):
    name, settings = filter_spec(source)
    return make_filter(name, **settings)


# -- results -> parameters -----------------------------------------------------------------------
def accel_values(model: AccelModel) -> dict[str, float]:
    """The 12 eq. 1–3 parameters of an AccelModel (ValueError if its matrix is singular)."""
    m = np.asarray(model.matrix, float)
    if abs(np.linalg.det(m)) < 1e-9:
        raise ValueError("accelerometer matrix is singular")
    ofs = -np.linalg.solve(m, np.asarray(model.offset_m_s2, float))
    out = {f"INS_ACCOFFS_{a}": float(ofs[i]) for i, a in enumerate(AXES)}
    out.update({f"INS_ACCSCAL_{a}": float(m[i, i]) for i, a in enumerate(AXES)})
    out.update({f"CAL_ACC_{rc}": float(m[AXES.index(rc[0]), AXES.index(rc[1])]) for rc in ACC_OFFDIAG})
    return out


def mag_values(model: MagModel) -> dict[str, float]:
    """COMPASS_OFS (mgauss, ArduPilot's sign), DIA and ODI of a MagModel (soft iron made symmetric)."""
    s = np.asarray(model.soft_iron, float)
    s = (s + s.T) / 2.0
    out = {f"COMPASS_OFS_{a}": -1e3 * float(model.offset_gauss[i]) for i, a in enumerate(AXES)}
    out.update({f"COMPASS_DIA_{a}": float(s[i, i]) for i, a in enumerate(AXES)})
    out.update({"COMPASS_ODI_X": float(s[0, 1]), "COMPASS_ODI_Y": float(s[0, 2]),
                "COMPASS_ODI_Z": float(s[1, 2])})
    return out


def gyro_values(model: GyroModel, thresholds: bool = True) -> dict[str, float]:
    """INS_GYROFFS (and, with `thresholds`, CAL_GYR_TH) of a GyroModel. Whether the threshold is
    used (AHRS_GYRO_TH) is a setting, not a calibration result, so it is not included."""
    out = {f"INS_GYROFFS_{a}": float(model.zero_rate_rad_s[i]) for i, a in enumerate(AXES)}
    if thresholds:
        out.update({f"CAL_GYR_TH_{a}": float(model.threshold_rad_s[i]) for i, a in enumerate(AXES)})
    return out


def trim_values(roll_rad: float, pitch_rad: float) -> dict[str, float]:
    """AHRS_TRIM_X/Y from a level fit's angles about *sensor* X and Y (ahrs.calibration.level).

    The FRD body of a flat board is the sensor frame turned 180° about X (ahrs.frames), so body X
    is sensor X and body Y is −sensor Y."""
    return {"AHRS_TRIM_X": float(roll_rad), "AHRS_TRIM_Y": -float(pitch_rad)}


def trim_angles(source: Registry | Mapping[str, float]) -> tuple[float, float]:
    """Inverse of trim_values: (roll_rad, pitch_rad) about sensor X and Y."""
    values = _values(source)
    return float(values["AHRS_TRIM_X"]), -float(values["AHRS_TRIM_Y"])


# The parameters the sensor models and the filter choice are built from (`sensor_models`, `filter_name`).
MODEL_PARAMS = (CALIBRATION_RESULTS - {"AHRS_TRIM_X", "AHRS_TRIM_Y"}) | {"AHRS_GYRO_TH", "AHRS_FILTER"}

# Which sensor a calibration result belongs to (AHRS_TRIM_* only turns the output: no sensor).
SENSOR_OF_PREFIX = {"INS_GYROFFS": "gyro", "CAL_GYR_TH": "gyro", "INS_ACC": "accel", "CAL_ACC_": "accel",
                    "COMPASS_": "mag"}


def filter_params(name: str) -> frozenset[str]:
    """The parameters filter `name` is built from (`filter_spec`)."""
    extra = {"AHRS_GYRO_TH", "CAL_GYR_TH_X", "CAL_GYR_TH_Y", "CAL_GYR_TH_Z"} if name == "paper" else set()
    return frozenset(FILTER_PARAMS[name].values()) | extra | {"AHRS_FILTER"}
