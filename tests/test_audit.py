"""The data-safety audit of tests/audit.py: every case passes, and docs/testing.md tabulates
what each one gave (``python tests/audit.py`` rewrites that table)."""

from __future__ import annotations

import audit


def test_every_audit_case_passes_and_the_docs_table_is_what_they_give():
    cases, observations = audit.cases_and_observations()
    failed = [
        f"{k}: {case.what}: {seen.words()}"
        for k, (case, seen) in enumerate(zip(cases, observations), start=1)
        if not audit.passes(case, seen)
    ]
    assert not failed, "\n".join(failed)
    assert len(cases) >= 118  # the 18 items of the audit that found them, and 100 more
    assert audit.docs_table() == audit.table(cases, observations)
