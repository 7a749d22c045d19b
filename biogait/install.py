"""Installing a model's C library into a prefix beside other packages, as CMake's install()
would: the model's own files, and only those, are written or replaced.

    lib/lib<model>.so.<version>          the library (mode 0755), SONAME lib<model>.so.<major.minor>
    lib/lib<model>.so.<major.minor>      a link to it (what programs load)
    lib/lib<model>.so                    a link to that (what the linker finds)
    include/<model>.h                    the header
    lib/pkgconfig/<model>.pc             pkg-config
    lib/cmake/<model>/<model>Config.cmake, <model>ConfigVersion.cmake
                                         find_package(<model> [version]), target <model>::<model>
    share/biogait/<model>.install.json   what this install wrote, each file's SHA-256

The library is compiled with portable flags (x86-64's baseline instruction set, no
``-march=native``) unless ``native`` is asked for.

Never losing a user's data (:mod:`.atomic`'s rules, for a prefix that other packages
share): every path is checked before anything is written. A path of the install that
exists already is replaced only if the last install's record lists it with the same content
(the same SHA-256, or the same link target): biogait wrote it and nobody changed it since.
Anything else there (a user's file of the same name, a folder, a link elsewhere) is refused
with one line naming it, and nothing is written. Every file is written under a temporary
name in its folder and renamed into place; the record is written first listing the old and
the new content as the install's own, so that an install cut short can be run again, then
rewritten with the new content only. Files of an earlier install that this one no longer
has (another version's library) are removed if they are unchanged. Other files in the
prefix, and the folders, are never touched. Installs of one model into one prefix take
turns (a lock file in ``share/biogait``).
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import stat
from dataclasses import dataclass, field
from pathlib import Path

from . import __version__
from .atomic import SIGNATURE, OutputError
from .model import GeneratedModel

RECORD = "share/biogait/{model}.install.json"
LIBRARY_MODE, FILE_MODE = 0o755, 0o644


def abi_version(version: str = __version__) -> str:
    """The part of the package version that names the library's ABI: major.minor (a 0.x
    release may change it at every minor version)."""
    return ".".join(version.split(".")[:2])


@dataclass(frozen=True)
class Install:
    """What an install writes into ``prefix``: ``files`` (relative path → bytes, mode) and
    ``links`` (relative path → the name it points to, in its own folder); ``complete``
    False for a plan whose library was not compiled (paths only, for a check)."""

    model: str
    prefix: Path
    files: dict[str, tuple[bytes, int]] = field(default_factory=dict)
    links: dict[str, str] = field(default_factory=dict)
    complete: bool = True

    @property
    def record(self) -> str:
        return RECORD.format(model=self.model)

    def entries(self) -> dict[str, str]:
        """Each path's record entry: ``sha256:<hex>`` of a file, ``link:<target>``."""
        entries = {
            path: "sha256:" + hashlib.sha256(data).hexdigest()
            for path, (data, _) in self.files.items()
        }
        entries.update({path: f"link:{target}" for path, target in self.links.items()})
        return entries


def library_files(
    model: GeneratedModel, prefix: Path, native: bool = False, compiled: bool = True
) -> Install:
    """The install of ``model`` into ``prefix`` (module docstring), the library compiled
    (cached) with portable flags, or with ``-march=native`` if ``native``; with
    ``compiled`` False its paths only (the library's content empty), for a check."""
    from .clib import (
        CFLAGS,
        PORTABLE_CFLAGS,
        cmake_config_text,
        cmake_version_text,
        compile_cached,
        pkg_config_text,
    )

    name, abi = model.name, abi_version()
    soname = f"lib{name}.so.{abi}"
    real = f"lib{name}.so.{__version__}"
    flags = (CFLAGS if native else PORTABLE_CFLAGS) + (f"-Wl,-soname,{soname}", "-lm")
    library = compile_cached([model.c_source], real, flags).read_bytes() if compiled else b""
    files = {
        f"lib/{real}": (library, LIBRARY_MODE),
        f"include/{name}.h": ((model.folder / f"{name}.h").read_bytes(), FILE_MODE),
        f"lib/pkgconfig/{name}.pc": (pkg_config_text(model).encode(), FILE_MODE),
        f"lib/cmake/{name}/{name}Config.cmake": (
            cmake_config_text(model, real, soname).encode(),
            FILE_MODE,
        ),
        f"lib/cmake/{name}/{name}ConfigVersion.cmake": (
            cmake_version_text(__version__).encode(),
            FILE_MODE,
        ),
    }
    links = {f"lib/{soname}": real, f"lib/lib{name}.so": soname}
    return Install(name, Path(prefix), files, links, compiled)


def _record_of(prefix: Path, record: str) -> dict[str, list[str]]:
    """The last install's record: path → the entries it counts as its own (empty if none
    or unreadable)."""
    try:
        data = json.loads((prefix / record).read_text(encoding="utf-8"))
        return {path: list(entries) for path, entries in data["files"].items()}
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return {}


def _entry_on_disk(path: Path) -> str | None:
    """What is at ``path`` as a record entry; None if nothing; "other" if it is neither a
    regular file nor a link."""
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        return None
    if stat.S_ISLNK(mode):
        return f"link:{os.readlink(path)}"
    if stat.S_ISREG(mode):
        return "sha256:" + hashlib.sha256(path.read_bytes()).hexdigest()
    return "other"


def check_install(install: Install, option: str = "--out") -> str:
    """Refuse (:class:`~.atomic.OutputError`, one line) what the install may not write;
    return what it would do, in words. Writes nothing."""
    prefix = install.prefix
    where = f"{option} = {str(prefix)!r}"
    if os.path.lexists(prefix) and not prefix.is_dir():
        raise OutputError(f"{where}: not a folder")
    if not prefix.exists() and not prefix.parent.is_dir():
        raise OutputError(f"{where}: its parent {str(prefix.parent)!r} is not a folder")
    own = _record_of(prefix, install.record)
    for relative in [*install.entries(), install.record]:
        for parent in list(Path(relative).parents)[-2::-1]:
            folder = prefix / parent
            if os.path.lexists(folder) and not folder.is_dir():
                raise OutputError(f"{where}: {parent.as_posix()} is not a folder")
        found = _entry_on_disk(prefix / relative)
        if found is not None and relative != install.record and found not in own.get(relative, []):
            raise OutputError(
                f"{where}: {relative} was not written by biogait's install of "
                f"{install.model} (or was changed since); remove it yourself or "
                "choose another prefix"
            )
        if found == "other" or (
            relative == install.record and found is not None and not found.startswith("sha256:")
        ):
            raise OutputError(f"{where}: {relative} is not a regular file")
    if not os.access(prefix if prefix.exists() else prefix.parent, os.W_OK):
        raise OutputError(f"{where}: not writable")
    replaced = sum(_entry_on_disk(prefix / p) is not None for p in install.entries())
    return (
        f"would install {install.model} into {prefix} ({len(install.entries())} files, "
        f"{replaced} of them replacing an earlier install's)"
    )


def _write_record(install: Install, entries: dict[str, list[str]]) -> None:
    path = install.prefix / install.record
    text = json.dumps(
        {"signature": f"{SIGNATURE} {__version__}", "model": install.model, "files": entries},
        indent=1,
        sort_keys=True,
    )
    _put_file(path, (text + "\n").encode(), FILE_MODE)


def _put_file(path: Path, data: bytes, mode: int) -> None:
    temporary = path.with_name(f".{path.name}.biogait-tmp-{os.getpid()}")
    with open(temporary, "wb") as handle:
        handle.write(data)
    os.chmod(temporary, mode)
    os.replace(temporary, path)


def _put_link(path: Path, target: str) -> None:
    temporary = path.with_name(f".{path.name}.biogait-tmp-{os.getpid()}")
    if os.path.lexists(temporary):
        os.unlink(temporary)
    os.symlink(target, temporary)
    os.replace(temporary, path)


def run_install(install: Install, option: str = "--out") -> list[Path]:
    """Install (module docstring), checked again under the lock; the paths written."""
    if not install.complete:
        raise ValueError(
            f"{install.model}: a plan without its compiled library cannot be installed"
        )
    prefix = install.prefix
    (prefix / install.record).parent.mkdir(parents=True, exist_ok=True)
    lock_path = (prefix / install.record).with_suffix(".lock")
    with open(lock_path, "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        check_install(install, option)
        old = _record_of(prefix, install.record)
        new = install.entries()
        _write_record(
            install,
            {
                path: sorted(set(old.get(path, [])) | {new.get(path, "")} - {""})
                for path in {*old, *new}
            },
        )
        for relative, (data, mode) in install.files.items():
            (prefix / relative).parent.mkdir(parents=True, exist_ok=True)
            _put_file(prefix / relative, data, mode)
        for relative, target in install.links.items():
            _put_link(prefix / relative, target)
        for relative in sorted(set(old) - set(new)):  # an earlier install's, not this one's
            if _entry_on_disk(prefix / relative) in old[relative]:
                os.unlink(prefix / relative)
        _write_record(install, {path: [entry] for path, entry in new.items()})
    return [prefix / relative for relative in [*install.files, *install.links]]
