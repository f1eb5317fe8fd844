"""Shared test setup."""

import os

# Rerun (the SDK and its CLI, also in subprocesses) must not send usage data from a test run.
os.environ["RERUN_ANALYTICS"] = "0"
