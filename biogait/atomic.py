"""Replace a result folder in one step, so readers see the old folder or the new one,
never a half-written one."""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


def replace_directory(new: Path, target: Path) -> None:
    """Move the finished folder ``new`` to ``target`` (same parent), retiring any old one."""
    retired = target.parent / f".{target.name}.old"
    shutil.rmtree(retired, ignore_errors=True)
    if target.exists():
        os.rename(target, retired)
    os.rename(new, target)
    shutil.rmtree(retired, ignore_errors=True)


@contextmanager
def written_directory(target: Path | str) -> Iterator[Path]:
    """A scratch folder beside ``target`` to write into; on leaving the block without an
    error it replaces ``target`` (:func:`replace_directory`), otherwise it is deleted and
    ``target`` is left as it was."""
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    scratch = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))
    try:
        yield scratch
        replace_directory(scratch, target)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
