"""The generated C model as a shared library: compiled on demand, cached, called via ctypes.

The library is built with the system C compiler (``$CC``, default ``cc``) from
``generated/<model>/<model>.c`` into a cache folder outside the repository
(``$BIOGAIT_CACHE``, default ``~/.cache/biogait``), keyed by a hash of the source, the
flags and the compiler's version, so a rebuild happens only when one of those changes.
Builds go to a temporary name and are renamed into place; a process that finds another
building the same library waits for it (a lock file beside it) instead of building it too.

Every function follows CasADi's C API (see the generated header): dense inputs and
outputs, column-major, ``double`` values.
"""

from __future__ import annotations

import ctypes
import fcntl
import hashlib
import os
import platform
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from .casadi_c_api import bind_casadi_symbol
from .model import GeneratedModel

# For another machine (an installed library, biogait/install.py), and for this one
PORTABLE_CFLAGS = ("-O3", "-fPIC", "-shared")
CFLAGS = PORTABLE_CFLAGS + ("-march=native",)
# With fast_libm (compile_casadi): gcc may inline the generated file's own helpers (sq,
# copies; otherwise called through the library's symbol table) and sqrt (no errno).
FAST_LIBM_FLAGS = ("-fno-semantic-interposition", "-fno-math-errno")
FAST_LIBM_HEADER = Path(__file__).with_name("fast_libm.h")


def cache_dir() -> Path:
    return Path(os.environ.get("BIOGAIT_CACHE", Path.home() / ".cache" / "biogait"))


def compiler() -> str:
    return os.environ.get("CC", "cc")


def _compiler_identity() -> bytes:
    try:
        return subprocess.run([compiler(), "--version"], capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as err:
        raise RuntimeError(f"C compiler {compiler()!r} not usable: {err}") from None


def build_key(sources: list[Path], flags: tuple[str, ...]) -> str:
    """Hash of the sources' bytes, the flags, the compiler and the machine."""
    digest = hashlib.sha256()
    for path in sources:
        digest.update(path.read_bytes())
    digest.update(" ".join(flags).encode())
    digest.update(_compiler_identity())
    digest.update(platform.machine().encode())
    return digest.hexdigest()[:16]


def compile_cached(
    sources: list[Path],
    output_name: str,
    flags: tuple[str, ...],
    include_dirs: tuple[Path, ...] = (),
    libraries: tuple[str, ...] = (),
) -> Path:
    """Compile ``sources`` to ``cache_dir()/<key>/<output_name>`` unless already there."""
    key = build_key(sources, flags + tuple(str(d) for d in include_dirs) + libraries)
    folder = cache_dir() / key
    target = folder / output_name
    if target.exists():
        return target
    folder.mkdir(parents=True, exist_ok=True)
    # one compiler run per library: a process that finds another compiling it waits
    with open(folder / f".{output_name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if target.exists():
            return target
        fd, temporary = tempfile.mkstemp(prefix=f".{output_name}.", dir=folder)
        os.close(fd)
        command = [
            compiler(),
            *flags,
            *[f"-I{d}" for d in include_dirs],
            *map(str, sources),
            "-o",
            temporary,
            *libraries,
        ]
        result = subprocess.run(command, capture_output=True, text=True)
        if result.returncode != 0:
            os.unlink(temporary)
            raise RuntimeError(
                f"compiling {output_name} failed: {' '.join(command)}\n{result.stderr}"
            )
        os.replace(temporary, target)
    return target


def compile_casadi(
    functions,
    name: str,
    optimization: str = "-O3",
    extra_source: str = "",
    fast_libm: bool = False,
    libraries: tuple[str, ...] = (),
) -> Path:
    """Generate C for CasADi ``functions`` into one file, compile it to a shared library
    (cached by hash) and return its path (load a function back with ``casadi.external``,
    or call it through ctypes with CasADi's C API). ``optimization`` replaces -O3 for
    very large sources, where gcc's time grows faster than the code gets faster.
    ``extra_source`` (C) is appended to the generated file: code that calls the functions
    directly. ``fast_libm``: the generated code's ``tanh`` and ``pow`` go to the faster
    stand-ins of ``fast_libm.h`` (same values to a few units in the last place), compiled
    with :data:`FAST_LIBM_FLAGS`: for the simulation, whose results are judged by
    tolerances, not for the collocation, whose Ipopt path follows the last bit.
    ``libraries`` (linker flags such as ``-lmvec``) are linked after the source."""
    import casadi as ca

    with tempfile.TemporaryDirectory() as scratch:
        generator = ca.CodeGenerator(f"{name}.c")
        for function in functions:
            generator.add(function)
        generator.generate(scratch + "/")
        path = Path(scratch) / f"{name}.c"
        text = path.read_text()
        if fast_libm:
            anchor = "#include <math.h>\n"
            if anchor not in text:
                raise RuntimeError(f"{name}.c: CasADi's generated C does not include math.h")
            text = text.replace(anchor, anchor + FAST_LIBM_HEADER.read_text(), 1)
        path.write_text(text + ("\n" + extra_source if extra_source else ""))
        flags = tuple(optimization if flag == "-O3" else flag for flag in CFLAGS)
        flags += FAST_LIBM_FLAGS if fast_libm else ()
        return compile_cached([path], f"lib{name}.so", flags, libraries=(*libraries, "-lm"))


def compiled_function(function, name: str, optimization: str = "-O3", derivatives: bool = False):
    """``function`` (and its Jacobian if ``derivatives``, for CasADi's first derivatives)
    generated to C as library ``name``, compiled (cached by hash) and loaded back as a
    CasADi function."""
    import casadi as ca

    functions = [function, function.jacobian()] if derivatives else [function]
    return ca.external(function.name(), str(compile_casadi(functions, name, optimization)))


def _dense_shapes(library: ctypes.CDLL, symbol: str, kind: str) -> list[tuple[int, int]]:
    """The (rows, columns) of each input (``kind`` "in") or output ("out") of a function in
    a library of CasADi's generated C, read from its ``<symbol>_sparsity_<kind>``; each must
    be dense (CasADi encodes a dense pattern as rows, columns, 1)."""
    count = getattr(library, f"{symbol}_n_{kind}")
    count.restype = ctypes.c_longlong
    pattern_of = getattr(library, f"{symbol}_sparsity_{kind}")
    pattern_of.restype = ctypes.POINTER(ctypes.c_longlong)
    shapes = []
    for i in range(count()):
        pattern = pattern_of(i)
        rows, columns = pattern[0], pattern[1]
        if pattern[2] != 1 and rows * columns:
            raise ValueError(f"{symbol}: {kind}put {i} is not dense")
        shapes.append((rows, columns))
    return shapes


class CompiledCall:
    """A CasADi function generated to C, compiled (cached by hash) and called through
    ctypes with numpy buffers: none of CasADi's per-call conversions, which cost more than
    a short function itself. Inputs and outputs must be dense; outputs are written into
    arrays allocated once and reused by every call (copy what you keep).
    :meth:`from_library` calls one already compiled, without the CasADi function."""

    def __init__(self, function, name: str, optimization: str = "-O3"):
        self._bind(compile_casadi([function], name, optimization), function.name())

    @classmethod
    def from_library(cls, path: Path, symbol: str) -> CompiledCall:
        call = cls.__new__(cls)
        call._bind(path, symbol)
        return call

    def _bind(self, path: Path, symbol: str) -> None:
        library = ctypes.CDLL(str(path))
        self.library_path = Path(path)
        self._library = library
        self._shapes_in = _dense_shapes(library, symbol, "in")
        shapes_out = _dense_shapes(library, symbol, "out")
        self._function, self._arg, self._res, self._iw, self._w = bind_casadi_symbol(
            library, symbol
        )
        # column-major outputs: stored transposed, returned as transposed views
        self._outputs = [np.zeros(shape[::-1]) for shape in shapes_out]
        for i, out in enumerate(self._outputs):
            self._res[i] = out.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        self._name = symbol

    def __call__(self, *inputs) -> list[np.ndarray]:
        if len(inputs) != len(self._shapes_in):
            raise TypeError(f"{self._name} takes {len(self._shapes_in)} inputs, got {len(inputs)}")
        kept = []  # the column-major copies must outlive the call
        for i, (value, shape) in enumerate(zip(inputs, self._shapes_in)):
            array = np.asfortranarray(np.asarray(value, dtype=float).reshape(shape, order="F"))
            kept.append(array)
            self._arg[i] = array.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        if self._function(self._arg, self._res, self._iw, self._w, 0) != 0:
            raise RuntimeError(f"{self._name} returned an error")
        return [out.T for out in self._outputs]


def source_fingerprint(folders, model: GeneratedModel, *settings) -> bytes:
    """What a compiled function built by biogait's code depends on, as bytes to hash: the
    source of every module in ``folders`` (Python packages, their subpackages included) and
    in this module's package, every file of the generated ``model``, CasADi's version and
    ``settings`` (their repr). Any edit to that code or model changes it."""
    import casadi as ca

    digest = hashlib.sha256(ca.__version__.encode())
    for folder in sorted({Path(__file__).parent, *map(Path, folders)}):
        for path in sorted(folder.rglob("*.py")):
            digest.update(path.relative_to(folder).as_posix().encode() + b"\0" + path.read_bytes())
    for path in sorted(p for p in model.folder.iterdir() if p.is_file()):
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    digest.update(repr(settings).encode())
    return digest.digest()


def compiled_library_by_inputs(
    build,
    name: str,
    inputs: bytes,
    extra_source: str = "",
    fast_libm: bool = False,
    emit=None,
    libraries: tuple[str, ...] = (),
) -> Path:
    """The library of :func:`compile_casadi` for the CasADi function ``build()`` returns
    (with ``extra_source``, ``fast_libm`` and ``libraries``; ``emit(function)``, if given,
    is more C made from the function, put before ``extra_source``), found by ``inputs``
    (:func:`source_fingerprint` of everything the function is built from) before it is
    built: a second process skips building the expression graph and generating its C,
    which take longer than loading the library. A file named by the hash of the inputs, the
    extra source, the libraries and the fast_libm header points to the cached library."""
    digest = hashlib.sha256(inputs + extra_source.encode() + " ".join(libraries).encode())
    if fast_libm:
        digest.update(FAST_LIBM_HEADER.read_bytes() + " ".join(FAST_LIBM_FLAGS).encode())
    pointer = cache_dir() / "by-inputs" / f"{digest.hexdigest()[:24]}-{name}"
    if pointer.exists():
        library = Path(pointer.read_text())
        if library.exists():
            return library
    function = build()
    source = (emit(function) + "\n" if emit else "") + extra_source
    library = compile_casadi(
        [function], name, extra_source=source, fast_libm=fast_libm, libraries=libraries
    )
    pointer.parent.mkdir(parents=True, exist_ok=True)
    fd, temporary = tempfile.mkstemp(prefix=f".{pointer.name}.", dir=pointer.parent)
    with os.fdopen(fd, "w") as scratch:
        scratch.write(str(library))
    os.replace(temporary, pointer)
    return library


def shared_library(model: GeneratedModel) -> Path:
    """Path of the compiled shared library of ``model`` (built if needed)."""
    return compile_cached([model.c_source], f"lib{model.name}.so", CFLAGS + ("-lm",))


class CLibrary:
    """ctypes access to a model's compiled functions, e.g. ``lib("mass_matrix", q, p)``."""

    def __init__(self, model: GeneratedModel):
        self.model = model
        self.path = shared_library(model)
        self._lib = ctypes.CDLL(str(self.path))
        self._calls = {}

    def _prepare(self, name: str):
        lib = self._lib
        spec = self.model.manifest["functions"][name]
        raw = self.model.manifest["c_symbols"]["raw"].replace("FUNCTION", name)
        function, arg, res, iw, w = bind_casadi_symbol(lib, raw)
        shapes_in = [tuple(io["shape"]) for io in spec["inputs"]]
        shapes_out = [tuple(io["shape"]) for io in spec["outputs"]]
        self._calls[name] = (function, arg, res, iw, w, shapes_in, shapes_out)

    def __call__(self, name: str, *inputs) -> list[np.ndarray]:
        """Call function ``name`` with dense inputs; returns dense outputs (numpy arrays of
        the manifest's shapes)."""
        if name not in self._calls:
            self._prepare(name)
        function, arg, res, iw, w, shapes_in, shapes_out = self._calls[name]
        if len(inputs) != len(shapes_in):
            raise TypeError(f"{name} takes {len(shapes_in)} inputs, got {len(inputs)}")
        buffers_in = []
        for i, (value, shape) in enumerate(zip(inputs, shapes_in)):
            array = np.ascontiguousarray(np.asarray(value, dtype=float).reshape(shape).T)
            buffers_in.append(array)
            arg[i] = array.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        outputs = [np.zeros(shape[::-1]) for shape in shapes_out]
        for i, out in enumerate(outputs):
            res[i] = out.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        if function(arg, res, iw, w, 0) != 0:
            raise RuntimeError(f"{name} returned an error")
        return [out.T.copy() for out in outputs]


def pkg_config_text(model: GeneratedModel) -> str:
    """A relocatable pkg-config file for the installed library (``${pcfiledir}``)."""
    from . import __version__

    return (
        f"# {model.name}: a biogait model; written by biogait {__version__}\n"
        "prefix=${pcfiledir}/../..\nlibdir=${prefix}/lib\nincludedir=${prefix}/include\n\n"
        f"Name: {model.name}\nDescription: biogait's generated planar multibody model "
        f"{model.name}\nVersion: {__version__}\n"
        f"Libs: -L${{libdir}} -Wl,-rpath,${{libdir}} -l{model.name} -lm\n"
        "Cflags: -I${includedir}\n"
    )


def cmake_config_text(model: GeneratedModel, library: str, soname: str) -> str:
    """``<model>Config.cmake``: the imported target ``<model>::<model>`` of the installed
    ``lib/<library>`` (its SONAME ``soname``), relocatable."""
    name = model.name
    return (
        f"# {name}: a biogait model. find_package({name}) then\n"
        f"# target_link_libraries(app PRIVATE {name}::{name}); written by biogait\n"
        'get_filename_component(_biogait_prefix "${CMAKE_CURRENT_LIST_DIR}/../../.." '
        "ABSOLUTE)\n"
        f"if(NOT TARGET {name}::{name})\n"
        f"  add_library({name}::{name} SHARED IMPORTED)\n"
        f"  set_target_properties({name}::{name} PROPERTIES\n"
        f'    IMPORTED_LOCATION "${{_biogait_prefix}}/lib/{library}"\n'
        f'    IMPORTED_SONAME "{soname}"\n'
        '    INTERFACE_INCLUDE_DIRECTORIES "${_biogait_prefix}/include"\n'
        "    INTERFACE_LINK_LIBRARIES m)\n"
        "endif()\n"
        f"set({name}_FOUND TRUE)\n"
    )


def cmake_version_text(version: str) -> str:
    """``<model>ConfigVersion.cmake`` for ``version``: a request for the same major.minor
    and no newer patch is compatible (the ABI is major.minor's); an exact request must
    match."""
    major, minor, *_ = version.split(".")
    return (
        "# written by biogait: find_package(<model> VERSION) against this install\n"
        f'set(PACKAGE_VERSION "{version}")\n'
        "set(PACKAGE_VERSION_COMPATIBLE FALSE)\n"
        "set(PACKAGE_VERSION_EXACT FALSE)\n"
        f'if(PACKAGE_FIND_VERSION_MAJOR STREQUAL "{major}" AND '
        f'PACKAGE_FIND_VERSION_MINOR STREQUAL "{minor}"\n'
        "   AND NOT PACKAGE_FIND_VERSION VERSION_GREATER PACKAGE_VERSION)\n"
        "  set(PACKAGE_VERSION_COMPATIBLE TRUE)\n"
        "endif()\n"
        "if(PACKAGE_FIND_VERSION VERSION_EQUAL PACKAGE_VERSION)\n"
        "  set(PACKAGE_VERSION_EXACT TRUE)\n"
        "endif()\n"
    )
