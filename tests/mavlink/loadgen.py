"""Moved to tests.support.loadgen (issue 14: one set of test helpers). This alias only keeps branches
written before the move importing; new code imports tests.support.loadgen. Delete once they landed."""
from tests.support.loadgen import *  # noqa: F401,F403
