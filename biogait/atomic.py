"""Result folders and files that never lose a user's data.

Every command that writes results goes through :class:`ResultFolder` (a folder of files)
or :class:`ResultFile` (one file). Both are context managers that do, in this order:

1. **Refuse up front**, before any computation, what they may not replace, with an
   :class:`OutputError` (one line; the CLI exits 2). :meth:`_Output.check` runs every one of
   these checks and nothing else, so ``--dry-run`` refuses exactly what the run would:
   - a folder is replaced only if it is empty or biogait wrote it and it holds nothing but
     what biogait wrote: its :data:`MARKER` file lists every file of the folder (the
     manifest), and any other entry, a user's file or folder, is refused by name;
   - a file only if biogait wrote it (it carries :data:`SIGNATURE` near its start or end);
   - a symbolic link, or a file where a folder is asked for (or the reverse), never;
   - no output inside another result folder (a re-run of that one would replace it), but
     for a file that joins the folder's result (:class:`ResultFile` with ``joins_result``,
     ``biogait animate``'s GIF), which is added to that folder's manifest under its lock;
   - no output inside a folder another biogait run is writing (its lock is held);
   - not the working folder or one of its ancestors;
   - no name too long for the file system once biogait's scratch suffix is added;
   - no input inside the output;
   - a parent that is a folder (no dangling link on the way) and may be written.
2. **Lock** the output (``flock`` on ``.NAME.biogait-lock`` beside it, or beside the result
   folder a file joins): a second run to the same output, or into it, is refused while the
   first holds it. A lock file the run made (locked under a scratch name before it is
   linked into place, so no other run can take it) is removed when it ends; an empty one it
   found (a killed run's, or anyone's) is used and left.
3. **Clean stale scratch** of a run that was killed: only folders named as this output's
   scratch that carry :data:`SCRATCH_MARKER` (or nothing, or a complete result of biogait's)
   and the PID of a process that no longer exists.
4. Hand out ``.path``, the scratch to write into: a folder ``.NAME.biogait-tmp-PID-HEX``
   beside the output (for a file, the file of the output's name inside such a folder). On
   SIGTERM the scratch is deleted and the process exits (143); SIGINT unwinds the block;
   either way the old output stays. (A SIGTERM handler of the caller's, or SIGTERM ignored
   as the process inherited it, is left alone.)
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
import json
import os
import re
import secrets
import shutil
import signal
import stat
import sys
import threading
from pathlib import Path

MARKER = ".biogait-result"  # in every result folder: what wrote it and the files it wrote
SCRATCH_MARKER = ".biogait-scratch"  # in every scratch folder while it is written: the PID
SIGNATURE = "written by biogait"  # in every result file's first or last SIGNATURE_WINDOW bytes
SIGNATURE_WINDOW = 65536
SCRATCH_TAG = "biogait-tmp"
LOCK_TAG = "biogait-lock"
RETIRED_TAG = "biogait-old"
_RENAME_EXCHANGE = 2  # linux/fs.h
# What biogait adds to an output's name beside it: ".NAME.biogait-tmp-PID-HEX8", with a PID
# of up to 7 digits (Linux's largest, 4194304), is the longest.
NAME_SUFFIX_BYTES = len(f"..{SCRATCH_TAG}-") + 7 + 1 + 8
# Room kept below the file system's path limit for what a command writes inside its scratch.
INNER_PATH_BYTES = 160
# The lock files this process holds: each one's descriptor, how many outputs share it
# (outputs nested in one run, such as an animation's GIF and MP4, share their folder's) and
# whether this process made the file (then it removes it on release).
_HELD_LOCKS: dict[Path, tuple[int, int, bool]] = {}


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


# the manifest -------------------------------------------------------------------------
def read_manifest(folder: Path) -> list[str] | None:
    """The files (paths relative to ``folder``, '/'-separated) that the :data:`MARKER` of
    the result folder ``folder`` says biogait wrote; None if it has no readable manifest
    (no marker, a marker that is not a regular file, or one without a file list)."""
    marker = folder / MARKER
    try:
        if not stat.S_ISREG(os.lstat(marker).st_mode):
            return None
        data = json.loads(marker.read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    files = data.get("files") if isinstance(data, dict) else None
    if not isinstance(files, list) or not all(isinstance(f, str) for f in files):
        return None
    return files


def write_manifest(folder: Path, command: str, files) -> None:
    """Write ``folder``'s :data:`MARKER`: biogait's signature, the command and ``files``."""
    from . import __version__

    text = (
        json.dumps(
            {"signature": f"{SIGNATURE} {__version__}", "command": command, "files": sorted(files)},
            indent=1,
        )
        + "\n"
    )
    write_text_atomically(folder / MARKER, text)


def files_below(folder: Path) -> list[str]:
    """Every regular file below ``folder`` (hidden ones too), relative and '/'-separated,
    the marker files left out."""
    found = []
    for root, _dirs, files in os.walk(folder):
        base = Path(root).relative_to(folder)
        for name in files:
            relative = (base / name).as_posix()
            if relative not in (MARKER, SCRATCH_MARKER):
                found.append(relative)
    return sorted(found)


def foreign_entry(folder: Path, own) -> str | None:
    """The first entry below ``folder`` (in sorted order, relative path) that is not
    biogait's: not the marker, not a regular file listed in ``own`` or in the manifest of a
    result folder nested on the way to one (a part of the result that another command, such
    as `animate`, added to), and not a folder on the way to one; None if there is none.
    Symbolic links are never followed."""
    own = set(own)
    parents = {p for f in own for p in _parents(f)}

    def walk(path: Path, prefix: str) -> str | None:
        with os.scandir(path) as entries:
            for entry in sorted(entries, key=lambda e: e.name):
                relative = f"{prefix}{entry.name}"
                if relative == MARKER and entry.is_file(follow_symlinks=False):
                    continue
                if relative in own and entry.is_file(follow_symlinks=False):
                    continue
                if relative in parents and entry.is_dir(follow_symlinks=False):
                    nested = read_manifest(Path(entry.path)) or []
                    own.update(f"{relative}/{name}" for name in nested)
                    parents.update(p for name in nested for p in _parents(f"{relative}/{name}"))
                    inner = walk(Path(entry.path), relative + "/")
                    if inner is not None:
                        return inner
                    continue
                return relative
        return None

    return walk(folder, "")


def _parents(relative: str) -> list[str]:
    parts = relative.split("/")
    return ["/".join(parts[:k]) for k in range(1, len(parts))]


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


def _process_exists(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # another user's process
    return True


def _lock_is_held(lock: Path) -> bool:
    """Whether another process holds the biogait lock file ``lock`` (False if there is
    none)."""
    try:
        fd = os.open(lock, os.O_RDONLY | os.O_NOFOLLOW)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    finally:
        os.close(fd)
    return False


def lock_path(target: Path) -> Path:
    """The lock file of the output ``target``: ``.NAME.biogait-lock`` beside it."""
    return target.parent / f".{target.name}.{LOCK_TAG}"


def result_folder_around(path: Path) -> Path | None:
    """The nearest folder above ``path`` (not ``path`` itself) that is a biogait result
    folder (holds :data:`MARKER`); None if there is none."""
    for ancestor in path.parents:
        if os.path.lexists(ancestor / MARKER):
            return ancestor
    return None


def _name_max(folder: Path) -> int:
    try:
        return os.pathconf(folder, "PC_NAME_MAX")
    except (OSError, ValueError):
        return 255


def _path_max(folder: Path) -> int:
    try:
        return os.pathconf(folder, "PC_PATH_MAX")
    except (OSError, ValueError):
        return 4096


class _Output:
    """What a folder and a file output share: the checks, the lock, the scratch, the
    signal handling. Subclasses say what may be replaced and how the output is committed."""

    kind = ""

    def __init__(self, target: Path | str, option: str = "--out", inputs=()):
        if str(target).strip() == "":
            raise OutputError(f"{option} = '': names no {self.kind}")
        self.given = str(target)
        self.target = Path(os.path.abspath(target))
        self.option = option
        self.inputs = [Path(p) for p in inputs if p is not None]
        self.path: Path | None = None
        self._scratch: Path | None = None  # the scratch folder (for a file, its folder)
        self._lock_fd: int | None = None
        self._old_handler = None
        self._keep_old = False

    @property
    def owner(self) -> Path:
        """The output whose lock and scratch this one uses: itself, or the result folder a
        file joins."""
        return self.target

    def discard(self) -> None:
        """Leave the target as it is when the block ends, even without an error (nothing
        would change, or the computation failed in a way the caller reports)."""
        self._keep_old = True

    # what may be replaced -------------------------------------------------------------
    def _check_target(self) -> None:
        raise NotImplementedError

    def _refuse(self, problem: str) -> None:
        raise OutputError(f"{self.option} = {self.given!r}: {problem}")

    def check(self) -> str:
        """Every up-front check (module docstring), touching nothing; what the run would do,
        in words."""
        self._check_names()
        self._check_place()
        if os.path.lexists(self.target) and self.target.is_symlink():
            self._refuse("is a symbolic link; name the real path")
        for path in self.inputs:
            if _inside(path, self.target):
                self._refuse(f"holds the input {path}; write the results elsewhere")
        if os.path.lexists(self.target):
            self._check_target()
        ancestor = self.target.parent
        while not os.path.lexists(ancestor) and ancestor != ancestor.parent:
            ancestor = ancestor.parent
        if ancestor.is_symlink() and not ancestor.exists():
            self._refuse(f"its parent {ancestor} is a symbolic link to nothing")
        if not ancestor.is_dir() or not os.access(ancestor, os.W_OK | os.X_OK):
            self._refuse(
                f"cannot write in {ancestor} ("
                + ("not a folder" if not ancestor.is_dir() else "no permission")
                + ")"
            )
        if lock_path(self.owner) not in _HELD_LOCKS and _lock_is_held(lock_path(self.owner)):
            self._refuse(self._locked_words(self.owner))
        for folder in self.target.parents:
            lock = lock_path(folder)
            if folder != self.owner and lock not in _HELD_LOCKS and _lock_is_held(lock):
                self._refuse(
                    f"lies inside {folder}, which another biogait run is writing; "
                    "wait for it or write elsewhere"
                )
        return self._plan()

    def _locked_words(self, folder: Path) -> str:
        return (
            "another biogait run is writing it"
            if folder == self.target
            else f"another biogait run is writing {folder}"
        ) + "; wait for it or choose another name"

    def _plan(self) -> str:
        raise NotImplementedError

    def _check_names(self) -> None:
        """Every name on the way, and the longest name and path biogait will create, fit
        the file system (NAME_MAX and PATH_MAX, read where the path exists)."""
        existing = self.target.parent  # (lexists: a path too long is an answer, not an error)
        while (
            not (os.path.lexists(existing) and os.path.isdir(existing))
            and existing != existing.parent
        ):
            existing = existing.parent
        name_max, path_max = _name_max(existing), _path_max(existing)
        for part in self.target.parent.parts[1:]:
            if len(os.fsencode(part)) > name_max:
                self._refuse(
                    f"a folder name of {len(os.fsencode(part))} bytes on the way "
                    f"({part[:24]}...); the file system allows {name_max}"
                )
        name = len(os.fsencode(self.owner.name))
        if name + NAME_SUFFIX_BYTES > name_max:
            self._refuse(
                f"a name of {name} bytes; at most {name_max - NAME_SUFFIX_BYTES} "
                f"(the file system allows {name_max}, and biogait's scratch name "
                f"adds {NAME_SUFFIX_BYTES})"
            )
        longest = (
            len(os.fsencode(str(self.target.parent)))
            + 1
            + len(os.fsencode(self.target.name))
            + NAME_SUFFIX_BYTES
            + INNER_PATH_BYTES
        )
        if longest >= path_max:
            limit = path_max - 1 - NAME_SUFFIX_BYTES - INNER_PATH_BYTES
            self._refuse(
                f"a path of {len(os.fsencode(str(self.target)))} bytes; at most "
                f"{limit} (the file system allows {path_max}, and biogait needs "
                "room for its scratch)"
            )

    def _check_place(self) -> None:
        """Not the working folder or an ancestor of it; not inside another result folder."""
        try:
            here = Path.cwd().resolve()
        except OSError:
            here = None
        resolved = self.target.resolve()
        if here is not None and (resolved == here or resolved in here.parents):
            self._refuse("is the working folder or holds it; name a folder inside it")
        around = result_folder_around(self.target)
        if around is not None and around != self.owner:
            self._refuse(
                f"lies inside the biogait result folder {around}, which a re-run "
                "of its command would replace; write it elsewhere"
            )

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
            self._scratch = self.owner.parent / (
                f".{self.owner.name}.{SCRATCH_TAG}-{os.getpid()}-{secrets.token_hex(4)}"
            )
            try:
                os.mkdir(self._scratch, 0o777)  # the umask applies
                (self._scratch / SCRATCH_MARKER).write_text(f"{SIGNATURE}: pid {os.getpid()}\n")
            except OSError as err:
                self._refuse(f"cannot write in {self.owner.parent} ({err.strerror})")
            self.path = self._scratch_path(self._scratch)
            self._catch_sigterm()
        except BaseException:
            if self._scratch is not None:
                _remove(self._scratch)
            self._unlock()
            raise
        return self

    def _scratch_path(self, scratch: Path) -> Path:
        raise NotImplementedError

    def __exit__(self, kind, error, trace):
        try:
            if kind is None and not self._keep_old:
                self._commit()
        finally:
            if self._scratch is not None:
                _remove(self._scratch)
            self._restore_sigterm()
            self._unlock()
        return False

    def _commit(self) -> None:
        raise NotImplementedError

    def _lock(self) -> None:
        lock = lock_path(self.owner)
        if lock in _HELD_LOCKS:  # this process holds it already: an output nested in its run
            fd, count, made = _HELD_LOCKS[lock]
            _HELD_LOCKS[lock] = (fd, count + 1, made)
            self._lock_fd = fd
            return
        while True:
            fd = self._new_lock(lock)
            if fd is not None:
                self._lock_fd = fd
                _HELD_LOCKS[lock] = (fd, 1, True)
                return
            try:  # one found (a killed run's, or anyone's empty file) is used and left
                fd = os.open(lock, os.O_RDWR | os.O_NOFOLLOW)
            except FileNotFoundError:
                continue  # its holder removed it meanwhile
            except OSError as err:
                if err.errno == errno.ELOOP:
                    self._refuse(f"{lock} is a symbolic link; biogait keeps its lock there")
                raise
            info = os.fstat(fd)
            if not stat.S_ISREG(info.st_mode) or info.st_size:
                os.close(fd)
                self._refuse(f"{lock} is not biogait's (empty) lock file; move it away")
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                self._refuse(self._locked_words(self.owner))
            try:  # the lock file may have been removed by its last holder meanwhile
                same = os.fstat(fd).st_ino == os.stat(lock).st_ino
            except FileNotFoundError:
                same = False
            if same:
                self._lock_fd = fd
                _HELD_LOCKS[lock] = (fd, 1, False)
                return
            os.close(fd)

    def _new_lock(self, lock: Path) -> int | None:
        """A new lock file at ``lock``, locked before it appears there (made under a scratch
        name, locked, then hard-linked into place), so that no other run can take a file this
        one made; its descriptor, or None if ``lock`` exists."""
        made = lock.with_name(
            f".{self.owner.name}.{SCRATCH_TAG}-{os.getpid()}-{secrets.token_hex(4)}"
        )
        fd = os.open(made, os.O_RDWR | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # a new file: never blocks
            os.link(made, lock)
        except FileExistsError:
            os.close(fd)
            return None
        except OSError as err:  # a file system without hard links: create it in place
            os.close(fd)
            if err.errno not in (errno.EPERM, errno.EOPNOTSUPP, errno.EXDEV, errno.EMLINK):
                raise
            return self._new_lock_in_place(lock)
        except BaseException:
            os.close(fd)
            raise
        finally:
            made.unlink(missing_ok=True)
        return fd

    @staticmethod
    def _new_lock_in_place(lock: Path) -> int | None:
        """A new lock file created at ``lock`` and then locked (where hard links are not
        available: a run that finds it in between may take it); its descriptor, or None if
        ``lock`` exists or was taken."""
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o666)
        except FileExistsError:
            return None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            return None
        return fd

    def _unlock(self) -> None:
        if self._lock_fd is None:
            return
        lock = lock_path(self.owner)
        fd, count, made = _HELD_LOCKS.pop(lock, (self._lock_fd, 1, False))
        if count > 1:
            _HELD_LOCKS[lock] = (fd, count - 1, made)
        else:
            if made:
                lock.unlink(missing_ok=True)
            os.close(fd)
        self._lock_fd = None

    def _clean_stale(self) -> None:
        """Scratch and retired copies of runs that were killed, beside the owner: under the
        lock, only those of processes that no longer exist (:func:`is_debris`)."""
        parent, name = self.owner.parent, self.owner.name
        for candidate in parent.glob(f".{glob_escape(name)}.biogait-*"):
            if is_debris(candidate, name):
                _remove(candidate)

    def _catch_sigterm(self) -> None:
        """On SIGTERM: delete the scratch, release the lock and exit 143 at once. (An
        exception raised from the handler could land inside a library's C++ call that
        swallows it.)"""
        if threading.current_thread() is not threading.main_thread():
            return
        if signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL:
            return

        def abort(signum, frame):
            if self._scratch is not None:
                _remove(self._scratch)
            self._unlock()
            os._exit(128 + signum)

        self._old_handler = signal.signal(signal.SIGTERM, abort)

    def _restore_sigterm(self) -> None:
        if self._old_handler is not None:
            signal.signal(signal.SIGTERM, self._old_handler)
            self._old_handler = None


def glob_escape(name: str) -> str:
    """``name`` with glob's special characters taken literally."""
    return re.sub(r"([*?\[])", r"[\1]", name)


def is_debris(path: Path, name: str) -> bool:
    """Whether ``path`` is what a killed biogait run left beside the output ``name``: a real
    folder named ``.NAME.biogait-tmp-PID-HEX`` (scratch) or ``.NAME.biogait-old-PID-HEX``
    (a retired result), whose PID is no process now, that holds nothing a user could have
    put there: it is empty, or carries :data:`SCRATCH_MARKER`, or is a complete result of
    biogait's (its manifest covers everything in it); or an empty regular file named as
    scratch, the lock file a run was killed making (:meth:`_Output._new_lock`)."""
    pattern = rf"\.{re.escape(name)}\.(?:{SCRATCH_TAG}|{RETIRED_TAG})-(\d+)-[0-9a-f]{{8}}"
    match = re.fullmatch(pattern, path.name)
    if match is None or path.is_symlink() or _process_exists(int(match.group(1))):
        return False
    if path.is_file():
        return match.group(0).startswith(f".{name}.{SCRATCH_TAG}") and path.stat().st_size == 0
    if not path.is_dir():
        return False
    if _first_entry(path) is None:
        return True
    marker = path / SCRATCH_MARKER
    if (
        marker.is_file()
        and not marker.is_symlink()
        and marker.read_text(errors="replace").startswith(SIGNATURE)
    ):
        return True
    manifest = read_manifest(path)
    return manifest is not None and foreign_entry(path, manifest) is None


class ResultFolder(_Output):
    """A result folder, written into ``.path`` and swapped in on success (module
    docstring). ``command`` is recorded in its :data:`MARKER` file with the list of the
    files written."""

    kind = "folder"

    def __init__(self, target, option: str = "--out", inputs=(), command: str = "biogait"):
        super().__init__(target, option, inputs)
        self.command = command

    def own_files(self) -> list[str] | None:
        """The files of the existing target that biogait wrote (its manifest); None if the
        target is not biogait's."""
        return read_manifest(self.target)

    def _mark(self) -> None:
        write_manifest(self.path, self.command, files_below(self.path))

    def _check_target(self) -> None:
        if not self.target.is_dir():
            self._refuse("is a file, not a folder; name a folder")
        own = self.own_files()
        if own is None:
            other = _first_entry(self.target)
            if other is not None:
                self._refuse(
                    f"holds files biogait did not write (e.g. {other!r}); choose "
                    "another name, or empty or remove the folder yourself"
                )
            return
        other = foreign_entry(self.target, own)
        if other is not None:
            self._refuse(
                f"holds {other!r}, which biogait did not write; move it out of the "
                "result folder (a re-run replaces the whole folder), or choose "
                "another name"
            )

    def _plan(self) -> str:
        if not self.target.exists():
            return f"{self.target} would be created"
        own = self.own_files()
        if own is None:
            return f"{self.target} (empty) would be filled"
        return (
            f"{self.target} would be replaced: it holds only what biogait wrote ({len(own)} files)"
        )

    def _scratch_path(self, scratch: Path) -> Path:
        return scratch  # SCRATCH_MARKER stays in it until the commit

    def _commit(self) -> None:
        self._mark()  # first: a run killed from here on leaves a complete result as debris
        (self.path / SCRATCH_MARKER).unlink()
        if not self.target.exists():
            os.rename(self.path, self.target)
            return
        self._check_target()
        if _exchange(self.path, self.target):
            return  # the old folder is at self.path now, deleted by __exit__
        retired = self.target.parent / (
            f".{self.target.name}.{RETIRED_TAG}-{os.getpid()}-{secrets.token_hex(4)}"
        )
        os.rename(self.target, retired)
        os.rename(self.path, self.target)
        _remove(retired)


class ResultFile(_Output):
    """One result file, written to ``.path`` (a file of the target's name in a scratch
    folder, so that writers that choose the format by its suffix still do) and renamed over
    the target on success. The writer must put :func:`signature_line` (or
    :data:`SIGNATURE`) into it, or a later run will refuse to replace it.

    With ``joins_result``, the file may go directly into a biogait result folder as a part
    of that result (an animation of a run): it takes the folder's lock and is added to the
    folder's manifest, so that a re-run of the folder's command replaces it with the rest."""

    kind = "file"

    def __init__(self, target, option: str = "--out", inputs=(), joins_result: bool = False):
        super().__init__(target, option, inputs)
        self.joins_result = joins_result

    @property
    def owner(self) -> Path:
        parent = self.target.parent
        if self.joins_result and read_manifest(parent) is not None:
            return parent
        return self.target

    def _check_target(self) -> None:
        if self.target.is_dir():
            self._refuse("is a folder; name a file")
        if not self.target.is_file():
            self._refuse("is not a regular file")
        if not written_by_biogait(self.target):
            self._refuse(
                "exists and biogait did not write it; choose another name, or remove it yourself"
            )

    def _plan(self) -> str:
        joins = f", added to the result in {self.owner}" if self.owner != self.target else ""
        verb = "replaced" if self.target.exists() else "created"
        return f"{self.target} would be {verb}{joins}"

    def _scratch_path(self, scratch: Path) -> Path:
        return scratch / self.target.name

    def _commit(self) -> None:
        if not written_by_biogait(self.path):
            raise RuntimeError(f"{self.path}: the writer left out biogait's signature")
        if os.path.lexists(self.target):
            self._check_target()
        if self.owner != self.target:
            own = read_manifest(self.owner) or []
            name = self.target.name
            if name not in own:
                data = json.loads((self.owner / MARKER).read_text(encoding="utf-8"))
                write_manifest(self.owner, data.get("command", "biogait"), [*own, name])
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
