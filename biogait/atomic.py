"""Result folders and files that never lose a user's data.

Every command that writes results goes through :class:`ResultFolder` (a folder of files)
or :class:`ResultFile` (one file). Both are context managers that do, in this order:

1. **Refuse up front**, before any computation, what they may not replace, with an
   :class:`OutputError` (one line; the CLI exits 2):
   - a folder is replaced only if biogait wrote it (it holds the :data:`MARKER` file) or it
     is empty; a file only if biogait wrote it (it carries :data:`SIGNATURE` near its start
     or end); a symbolic link, or a file where a folder is asked for (or the reverse),
     never;
   - no input may lie inside the output;
   - the parent is created, and must be writable: the scratch space is made there now.
2. **Lock** the output (``flock`` on ``.NAME.biogait-lock`` beside it): a second run to the
   same output is refused while the first holds it.
3. **Clean stale scratch** of a run that was killed (``.NAME.biogait-tmp-*`` beside it);
   the lock makes that safe.
4. Hand out ``.path``, the scratch to write into. On SIGTERM the scratch is deleted and
   the process exits (143); SIGINT unwinds the block; either way the old output stays. (A
   SIGTERM handler of the caller's, or SIGTERM ignored as the process inherited it, is
   left alone.)
5. On leaving the block without an error, **replace the output in one step**: a folder by
   ``renameat2(RENAME_EXCHANGE)``, so that a reader finds the old folder or the new one and
   never none (a plain pair of renames where the platform lacks it); a file by
   ``rename``. On an error the scratch is deleted and the output left as it was.

Permissions follow the umask. Nothing here deletes a file that biogait did not write.
"""

from __future__ import annotations

import ctypes
import errno
import fcntl
import os
import secrets
import shutil
import signal
import sys
import threading
from pathlib import Path

MARKER = ".biogait-result"  # in every result folder: what wrote it
SIGNATURE = "written by biogait"  # in every result file's first or last SIGNATURE_WINDOW bytes
SIGNATURE_WINDOW = 65536
SCRATCH_TAG = "biogait-tmp"
LOCK_TAG = "biogait-lock"
RETIRED_TAG = "biogait-old"
_RENAME_EXCHANGE = 2  # linux/fs.h


class OutputError(Exception):
    """An output that may not be written: one line naming it, its option and why."""


def signature_line(comment: str = "#") -> str:
    """The line that marks a text file as biogait's, in the file format's comment syntax."""
    from . import __version__

    return f"{comment} {SIGNATURE} {__version__}"


def written_by_biogait(path: Path) -> bool:
    """Whether the regular file ``path`` carries :data:`SIGNATURE` near its start or end."""
    needle = SIGNATURE.encode()
    with open(path, "rb") as handle:
        head = handle.read(SIGNATURE_WINDOW)
        if needle in head:
            return True
        handle.seek(0, os.SEEK_END)
        size = handle.tell()
        handle.seek(max(0, size - SIGNATURE_WINDOW))
        return needle in handle.read()


def _first_entry(folder: Path) -> str | None:
    with os.scandir(folder) as entries:
        for entry in entries:
            return entry.name
    return None


def _inside(path: Path, folder: Path) -> bool:
    try:
        path.resolve().relative_to(folder.resolve())
        return True
    except ValueError:
        return False


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths atomically (Linux renameat2); False where the platform cannot."""
    if not sys.platform.startswith("linux"):
        return False
    libc = ctypes.CDLL(None, use_errno=True)
    renameat2 = getattr(libc, "renameat2", None)
    if renameat2 is None:
        return False
    at_fdcwd = -100
    if renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    code = ctypes.get_errno()
    if code in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):
        return False
    raise OSError(code, os.strerror(code), str(a), None, str(b))


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        path.unlink(missing_ok=True)


class _Output:
    """What a folder and a file output share: the checks, the lock, the scratch, the
    signal handling. Subclasses say what may be replaced and how the scratch is made."""

    kind = ""

    def __init__(self, target: Path | str, option: str = "--out", inputs=()):
        if str(target).strip() == "":
            raise OutputError(f"{option} = '': names no {self.kind}")
        self.given = str(target)
        self.target = Path(target).absolute()
        self.option = option
        self.inputs = [Path(p) for p in inputs if p is not None]
        self.path: Path | None = None
        self._lock_fd: int | None = None
        self._lock_path = self.target.parent / f".{self.target.name}.{LOCK_TAG}"
        self._old_handler = None
        self._keep_old = False

    def discard(self) -> None:
        """Leave the target as it is when the block ends, even without an error (nothing
        would change, or the computation failed in a way the caller reports)."""
        self._keep_old = True

    # what may be replaced -------------------------------------------------------------
    def _check_target(self) -> None:
        raise NotImplementedError

    def _make_scratch(self, path: Path) -> None:
        raise NotImplementedError

    def _refuse(self, problem: str) -> None:
        raise OutputError(f"{self.option} = {self.given!r}: {problem}")

    def check(self) -> None:
        """The up-front checks, without touching anything: what the target is, the inputs,
        and whether the nearest existing parent is a folder that may be written."""
        if self.target.is_symlink():
            self._refuse("is a symbolic link; name the real path")
        for path in self.inputs:
            if _inside(path, self.target):
                self._refuse(f"holds the input {path}; write the results elsewhere")
        if self.target.exists():
            self._check_target()
        ancestor = self.target.parent
        while not ancestor.exists() and ancestor != ancestor.parent:
            ancestor = ancestor.parent
        if not ancestor.is_dir() or not os.access(ancestor, os.W_OK | os.X_OK):
            self._refuse(f"cannot write in {ancestor} (" + (
                "not a folder" if not ancestor.is_dir() else "no permission") + ")")

    # the lifecycle --------------------------------------------------------------------
    def __enter__(self):
        self.check()
        try:
            self.target.parent.mkdir(parents=True, exist_ok=True)
            self._lock()
        except OSError as err:
            self._refuse(f"cannot write in {self.target.parent} ({err.strerror})")
        try:
            self._clean_stale()
            self.check()  # again under the lock: another run may have written it meanwhile
            self.path = self.target.parent / (
                f".{self.target.name}.{SCRATCH_TAG}-{os.getpid()}-{secrets.token_hex(4)}"
                f"{self.target.suffix}")
            try:
                self._make_scratch(self.path)
            except OSError as err:
                self._refuse(f"cannot write in {self.target.parent} ({err.strerror})")
            self._catch_sigterm()
        except BaseException:
            if self.path is not None:
                _remove(self.path)
            self._unlock()
            raise
        return self

    def __exit__(self, kind, error, trace):
        try:
            if kind is None and not self._keep_old:
                self._commit()
        finally:
            if self.path is not None:
                _remove(self.path)
            self._restore_sigterm()
            self._unlock()
        return False

    def _commit(self) -> None:
        raise NotImplementedError

    def _lock(self) -> None:
        while True:
            fd = os.open(self._lock_path, os.O_RDWR | os.O_CREAT, 0o666)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                raise OutputError(f"{self.option} = {self.given!r}: another biogait run is "
                                  "writing it; wait for it or choose another name")
            try:  # the lock file may have been removed by its last holder meanwhile
                same = os.fstat(fd).st_ino == os.stat(self._lock_path).st_ino
            except FileNotFoundError:
                same = False
            if same:
                self._lock_fd = fd
                return
            os.close(fd)

    def _unlock(self) -> None:
        if self._lock_fd is None:
            return
        self._lock_path.unlink(missing_ok=True)
        os.close(self._lock_fd)
        self._lock_fd = None

    def _clean_stale(self) -> None:
        """Scratch and retired copies of runs that were killed: only the lock's holder
        writes them, so under the lock any that exist are debris."""
        for tag in (SCRATCH_TAG, RETIRED_TAG):
            for debris in self.target.parent.glob(f".{self.target.name}.{tag}-*"):
                _remove(debris)

    def _catch_sigterm(self) -> None:
        """On SIGTERM: delete the scratch, release the lock and exit 143 at once. (An
        exception raised from the handler could land inside a library's C++ call that
        swallows it.)"""
        if threading.current_thread() is not threading.main_thread():
            return
        if signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL:
            return

        def abort(signum, frame):
            if self.path is not None:
                _remove(self.path)
            self._unlock()
            os._exit(128 + signum)
        self._old_handler = signal.signal(signal.SIGTERM, abort)

    def _restore_sigterm(self) -> None:
        if self._old_handler is not None:
            signal.signal(signal.SIGTERM, self._old_handler)
            self._old_handler = None


class ResultFolder(_Output):
    """A result folder, written into ``.path`` and swapped in on success (module
    docstring). ``command`` is recorded in its :data:`MARKER` file."""

    kind = "folder"

    def __init__(self, target, option: str = "--out", inputs=(), command: str = "biogait"):
        super().__init__(target, option, inputs)
        self.command = command

    def written_by_biogait(self) -> bool:
        """Whether the existing target folder is one that biogait wrote."""
        return (self.target / MARKER).is_file()

    def _mark(self) -> None:
        from . import __version__

        (self.path / MARKER).write_text(f"{SIGNATURE} {__version__}: {self.command}\n")

    def _check_target(self) -> None:
        if not self.target.is_dir():
            self._refuse("is a file, not a folder; name a folder")
        if self.written_by_biogait():
            return
        other = _first_entry(self.target)
        if other is not None:
            self._refuse(f"holds files biogait did not write (e.g. {other!r}); choose another "
                         "name, or empty or remove the folder yourself")

    def _make_scratch(self, path: Path) -> None:
        os.mkdir(path, 0o777)  # the umask applies

    def _commit(self) -> None:
        self._mark()
        if not self.target.exists():
            os.rename(self.path, self.target)
            return
        self._check_target()
        if _exchange(self.path, self.target):
            return  # the old folder is at self.path now, deleted by __exit__
        retired = self.target.parent / (f".{self.target.name}.{RETIRED_TAG}-"
                                        f"{secrets.token_hex(4)}")
        os.rename(self.target, retired)
        os.rename(self.path, self.target)
        _remove(retired)


class ResultFile(_Output):
    """One result file, written to ``.path`` (with the target's suffix, so that writers
    that choose the format by it still do) and renamed over the target on success. The
    writer must put :func:`signature_line` (or :data:`SIGNATURE`) into it, or a later run
    will refuse to replace it."""

    kind = "file"

    def _check_target(self) -> None:
        if self.target.is_dir():
            self._refuse("is a folder; name a file")
        if not self.target.is_file():
            self._refuse("is not a regular file")
        if not written_by_biogait(self.target):
            self._refuse("exists and biogait did not write it; choose another name, or "
                         "remove it yourself")

    def _make_scratch(self, path: Path) -> None:
        os.close(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))

    def _commit(self) -> None:
        if not written_by_biogait(self.path):
            raise RuntimeError(f"{self.path}: the writer left out biogait's signature")
        if self.target.exists():
            self._check_target()
        os.replace(self.path, self.target)


def write_text_atomically(path: Path, text: str) -> None:
    """Replace ``path`` by ``text`` through a temporary name in the same folder: readers see
    the old file or the new one. For a file the caller already owns (a result folder's
    scratch, or a section biogait maintains in a user's file); new outputs use
    :class:`ResultFile`."""
    path = Path(path)
    scratch = path.with_name(f".{path.name}.{SCRATCH_TAG}-{os.getpid()}-{secrets.token_hex(4)}")
    try:
        scratch.write_text(text, encoding="utf-8")
        os.replace(scratch, path)
    finally:
        scratch.unlink(missing_ok=True)
