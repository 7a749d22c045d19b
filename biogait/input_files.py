"""Reading a user's input file as text, refusing what is not one: an empty path, a folder,
a FIFO or device (which would hang or never end), a file over :data:`MAX_INPUT_BYTES`, or
bytes that are not UTF-8. Each refusal is an :class:`InputFileError`, one line naming the
file."""

from __future__ import annotations

import os
import stat
from pathlib import Path

MAX_INPUT_BYTES = 16 * 2**20  # model, controller, reference and weights files are KBs


class InputFileError(ValueError):
    """An input file that cannot be read as text: ``path: problem``."""

    def __init__(self, path, problem: str):
        self.path, self.problem = path, problem
        super().__init__(f"{path}: {problem}")


def read_text(path: Path | str) -> str:
    """The UTF-8 text of the regular file ``path``."""
    if str(path).strip() == "":
        raise InputFileError(repr(str(path)), "no file named (an empty path)")
    path = Path(path)
    try:
        info = os.stat(path)
    except FileNotFoundError:
        raise InputFileError(path, "no such file") from None
    except OSError as err:
        raise InputFileError(path, f"cannot be read ({err.strerror})") from None
    if stat.S_ISDIR(info.st_mode):
        raise InputFileError(path, "is a folder, not a file")
    if not stat.S_ISREG(info.st_mode):
        raise InputFileError(path, "is not a regular file (a FIFO, socket or device)")
    if info.st_size > MAX_INPUT_BYTES:
        raise InputFileError(
            path, f"{info.st_size} bytes, more than an input file of {MAX_INPUT_BYTES} bytes can be"
        )
    try:
        data = path.read_bytes()
    except OSError as err:
        raise InputFileError(path, f"cannot be read ({err.strerror})") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise InputFileError(path, f"not UTF-8 text (byte {err.start})") from None
