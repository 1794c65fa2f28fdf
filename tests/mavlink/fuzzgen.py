"""Moved to tests.support.fuzzgen (issue 14: one set of test helpers). This alias only keeps branches
written before the move importing; new code imports tests.support.fuzzgen. Delete once they landed."""
from tests.support.fuzzgen import *  # noqa: F401,F403
