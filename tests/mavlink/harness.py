"""Moved to tests.support.unit (issue 14: one set of test helpers). This alias only keeps branches
written before the move importing; new code imports tests.support.unit. Delete once they landed."""
from tests.support.unit import *  # noqa: F401,F403
