"""A pytest plugin: with BIOGAIT_NO_SKIPS set (as CI sets it), a skipped test fails, so that
a missing oracle or tool cannot pass for a pass. Loaded by conftest.py."""

from __future__ import annotations

import os

import pytest

NO_SKIPS = "BIOGAIT_NO_SKIPS"


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if os.environ.get(NO_SKIPS) and report.skipped and not hasattr(report, "wasxfail"):
        reason = report.longrepr[-1] if isinstance(report.longrepr, tuple) else report.longrepr
        report.outcome = "failed"
        report.longrepr = f"skipped while {NO_SKIPS} is set: {reason}"
