"""Moved to tests.support.signer (issue 14: one set of test helpers). This alias only keeps branches
written before the move importing; new code imports tests.support.signer. Delete once they landed."""
from tests.support.signer import *  # noqa: F401,F403
