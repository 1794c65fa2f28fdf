"""Calibration: pure fits (no I/O, no MAVLink) and the models that apply their results."""
from .models import AccelModel, GyroModel, MagModel, SensorModels

__all__ = ["AccelModel", "GyroModel", "MagModel", "SensorModels"]
