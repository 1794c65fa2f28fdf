"""Moved to tests.support.rawpeer (issue 14: one set of test helpers). This alias only keeps branches
written before the move importing; new code imports tests.support.rawpeer. Delete once they landed."""
from tests.support.rawpeer import *  # noqa: F401,F403
