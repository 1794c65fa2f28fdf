"""Moved to tests.support.fakeunit (issue 14: one set of test helpers). This alias only keeps branches
written before the move importing; new code imports tests.support.fakeunit. Delete once they landed."""
from tests.support.fakeunit import *  # noqa: F401,F403
