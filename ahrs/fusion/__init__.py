"""Orientation filters behind one interface (`OrientationFilter`), chosen by name."""
from .base import FILTER_NAMES, OrientationFilter, make_filter

__all__ = ["FILTER_NAMES", "OrientationFilter", "make_filter"]
