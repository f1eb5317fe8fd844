"""Shared test setup."""

import os

# Rerun (the SDK and its CLI, also in subprocesses) must not send usage data from a test run.
os.environ["RERUN_ANALYTICS"] = "0"

# Property and fuzz tests draw the same examples on every run (``derandomize``), so a CI run passes or fails on
# the code, not on luck; ``HYPOTHESIS_PROFILE=explore pytest`` searches afresh (random examples, more of them).
from hypothesis import settings  # noqa: E402

settings.register_profile("ci", derandomize=True)
settings.register_profile("explore", max_examples=1000)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
