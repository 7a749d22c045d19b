"""Write (or check) ``generated/<model>/``: CasADi serializations, C source and header,
and ``manifest.json``.

Output is deterministic: the same model file and generator sources give the same bytes
on any machine. The one exception is the manifest's ``timing`` entry (how long the
derivation took), a measurement rather than an output: comparisons ignore it, and an
unchanged model is not rewritten, so regenerating twice leaves git clean.

Writing is atomic and safe (biogait/atomic.py): everything goes to a scratch folder beside
the target, which then replaces the old folder in one step; a failure before that leaves
the old files untouched, and a folder the generator did not write is never replaced.
"""

from __future__ import annotations

import hashlib
import json
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import sympy as sp

from ..atomic import SCRATCH_MARKER, OutputError, ResultFolder, write_text_atomically
from .c_api import api_code, prefixed, raw_name
from .casadi_functions import FUNCTION_NAMES, build_functions
from .derive import derive
from .model_file import Model, load_model

GENERATOR_DIR = Path(__file__).resolve().parent
VOLATILE_KEY = "timing"
PACKAGE_INIT = '"""Generated model files, one folder per model: see ``biogait regenerate``."""\n'


@dataclass
class Report:
    """What a regeneration did: the model, whether files changed, and the timings (s)."""

    model: str
    target: Path
    changed: bool
    derive_seconds: float
    emit_seconds: float
    instructions: dict[str, int]


# CasADi's header defines casadi_real and casadi_int unless the includer has: the public
# header defines them for its own declarations only, and restores the includer's
# (push_macro / pop_macro, which GCC, Clang and MSVC know)
_CASADI_DEFAULTS = {"casadi_real": "double", "casadi_int": "long long int"}


def public_header(path: Path, name: str, api_header: str) -> str:
    """The model's header from CasADi's at ``path``, with the convenience API
    ``api_header`` before its closing ``extern "C"``, an include guard (``<NAME>_H``), and
    CasADi's type macros defined for its declarations only."""
    text = path.read_text()
    closing = '#ifdef __cplusplus\n} /* extern "C" */\n#endif\n'
    opening = '#ifdef __cplusplus\nextern "C" {\n#endif\n'
    if not text.endswith(closing) or opening not in text:
        raise RuntimeError(f"{path}: CasADi's header does not open and end as expected")
    for macro in _CASADI_DEFAULTS:
        block = f"#ifndef {macro}\n#define {macro} {_CASADI_DEFAULTS[macro]}\n#endif\n"
        if block not in text:
            raise RuntimeError(f"{path}: CasADi's header does not define {macro} as expected")
        text = text.replace(block, "")
    guard = f"{name.upper()}_H"
    types = "".join(
        f'#pragma push_macro("{m}")\n#undef {m}\n#define {m} {_CASADI_DEFAULTS[m]}\n'
        for m in _CASADI_DEFAULTS
    )
    restore = "".join(f'#undef {m}\n#pragma pop_macro("{m}")\n' for m in _CASADI_DEFAULTS)
    head, body = text.split(opening, 1)
    return (
        f"{head}#ifndef {guard}\n#define {guard}\n\n#include <stddef.h>\n\n{types}\n{opening}"
        f"\n{body[: -len(closing)].lstrip()}{api_header}{closing}\n{restore}\n"
        f"#endif /* {guard} */\n"
    )


def generator_hash() -> str:
    """SHA-256 over the generator's sources (file names and bytes, sorted by name)."""
    digest = hashlib.sha256()
    for path in sorted(GENERATOR_DIR.glob("*.py")):
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def _io(fn: ca.Function, inputs: bool) -> list[dict]:
    count = fn.n_in() if inputs else fn.n_out()
    name = fn.name_in if inputs else fn.name_out
    sparsity = fn.sparsity_in if inputs else fn.sparsity_out
    return [{"name": name(i), "shape": list(sparsity(i).shape)} for i in range(count)]


def _manifest(
    model: Model,
    model_bytes: bytes,
    sym,
    functions: dict[str, ca.Function],
    timing: dict[str, float],
) -> dict:
    return {
        "model": model.name,
        "model_file_sha256": hashlib.sha256(model_bytes).hexdigest(),
        "generator_sha256": generator_hash(),
        "casadi_version": ca.__version__,
        "sympy_version": sp.__version__,
        "coordinates": list(model.coordinates),
        "actuated": list(model.actuated),
        "unactuated": list(model.unactuated),
        "base": {
            "body": model.base.body,
            "rotation": model.base.rotation,
            "x": model.base.x,
            "y": model.base.y,
        },
        "bodies": [
            {"name": b.name, "parent": b.parent, "joint": b.joint, "length": b.length}
            for b in model.bodies
        ],
        "points": [{"name": pt.name, "body": pt.body, "radius": pt.radius} for pt in model.points],
        "contact": None
        if model.contact is None
        else {"law": model.contact.law, **dict(sorted(model.contact.constants.items()))},
        "roles": None if model.roles is None else vars(model.roles),
        "parameters": [{"name": par.name, "default": par.default} for par in sym.parameters],
        "functions": {
            name: {
                "inputs": _io(fn, True),
                "outputs": _io(fn, False),
                "instructions": fn.n_instructions(),
                "nodes": fn.n_nodes(),
            }
            for name, fn in functions.items()
        },
        "forward_dynamics_method": model.forward_dynamics_method,
        "layout": "dense, column-major; f stacks (fx, fy, mz) per point in the ground frame",
        "c_symbols": {"raw": raw_name(model.name, "FUNCTION"), "api": f"{model.name}_FUNCTION"},
        VOLATILE_KEY: {k: round(v, 3) for k, v in timing.items()},
    }


def _write_outputs(
    model: Model, model_bytes: bytes, folder: Path, progress=None
) -> tuple[dict, dict]:
    """Derive, build and emit every file into ``folder``; ``progress(text)``, if given, is
    told of each stage as it starts."""
    say = progress or (lambda text: None)
    start = time.perf_counter()
    say(
        f"deriving {model.name} ({len(model.bodies)} bodies, {len(model.coordinates)} "
        "coordinates) with SymPy"
    )
    sym = derive(model)
    say(f"building the CasADi functions ({time.perf_counter() - start:.1f} s so far)")
    functions = build_functions(sym)
    derived = time.perf_counter()
    say(f"writing the CasADi files and C code ({derived - start:.1f} s so far)")
    for name in FUNCTION_NAMES:
        functions[name].save(str(folder / f"{name}.casadi"))
    generator = ca.CodeGenerator(f"{model.name}.c", {"with_header": True})
    for function in prefixed(model.name, functions):
        generator.add(function)
    generator.generate(str(folder) + "/")
    timing = {"derive_seconds": derived - start, "emit_seconds": time.perf_counter() - derived}
    manifest = _manifest(model, model_bytes, sym, functions, timing)
    api_header, api_source = api_code(model, manifest, functions)
    header = folder / f"{model.name}.h"
    header.write_text(public_header(header, model.name, api_header))
    with open(folder / f"{model.name}.c", "a") as source:
        source.write(api_source)
    (folder / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n")
    return manifest, functions


def _comparable(folder: Path) -> dict[str, bytes]:
    """Every file's bytes, the manifest without its timing entry (a scratch folder's
    marker left out)."""
    files = {}
    for path in sorted(folder.iterdir()):
        if path.name == SCRATCH_MARKER:
            continue
        data = path.read_bytes()
        if path.name == "manifest.json":
            manifest = json.loads(data)
            manifest.pop(VOLATILE_KEY, None)
            data = json.dumps(manifest, indent=2).encode()
        files[path.name] = data
    return files


class GeneratedFolder(ResultFolder):
    """``generated_root/<model>/`` as a result folder (biogait/atomic.py): biogait's own if
    its manifest.json is the generator's, which names the files it wrote (one ``.casadi``
    per function, the model's ``.c`` and ``.h``, and itself). It carries no marker file, so
    that its bytes are the generator's alone."""

    def own_files(self) -> list[str] | None:
        try:
            manifest = json.loads((self.target / "manifest.json").read_text())
        except (OSError, ValueError):
            return None
        if not isinstance(manifest, dict) or "generator_sha256" not in manifest:
            return None
        model = manifest.get("model")
        functions = manifest.get("functions")
        if not isinstance(model, str) or not isinstance(functions, dict):
            return None
        return [
            "manifest.json",
            f"{model}.c",
            f"{model}.h",
            *(f"{name}.casadi" for name in functions),
        ]

    def _mark(self) -> None:
        pass


def _package_init_current(generated_root: Path) -> bool:
    init = generated_root / "__init__.py"
    return init.exists() and init.read_text() == PACKAGE_INIT


def check_package_init(generated_root: Path) -> None:
    """generated_root/__init__.py is replaced only if the generator wrote it."""
    init = generated_root / "__init__.py"
    if init.is_symlink() or (
        init.exists()
        and (not init.is_file() or "biogait regenerate" not in init.read_text(errors="replace"))
    ):
        raise OutputError(
            f"--out = {str(generated_root)!r}: its __init__.py is not the "
            "generator's; choose another generated root"
        )


def differences(model_path: Path, generated_root: Path) -> list[str]:
    """Files of ``generated_root/<model>/`` that differ from what the generator produces
    now (empty when up to date)."""
    model = load_model(model_path)
    target = generated_root / model.name
    with tempfile.TemporaryDirectory() as scratch:
        _write_outputs(model, Path(model_path).read_bytes(), Path(scratch))
        fresh = _comparable(Path(scratch))
    problems = (
        [] if _package_init_current(generated_root) else [str(generated_root / "__init__.py")]
    )
    current = _comparable(target) if target.is_dir() else {}
    for name in sorted(set(fresh) | set(current)):
        if fresh.get(name) != current.get(name):
            problems.append(str(target / name))
    return problems


def regenerate(model_path: Path, generated_root: Path, progress=None) -> Report:
    """Derive and emit the model into ``generated_root/<model>/`` atomically; leave the
    folder untouched if its content would not change. ``progress(text)`` hears of each
    stage. Refuses (OutputError) a target folder or __init__.py that the generator did not
    write."""
    model = load_model(model_path)
    model_bytes = Path(model_path).read_bytes()
    target = generated_root / model.name
    check_package_init(generated_root)
    with GeneratedFolder(target, "--out", inputs=[model_path]) as output:
        manifest, functions = _write_outputs(model, model_bytes, output.path, progress)
        changed = not target.is_dir() or _comparable(target) != _comparable(output.path)
        if not changed:
            output.discard()
    if not _package_init_current(generated_root):
        write_text_atomically(generated_root / "__init__.py", PACKAGE_INIT)
    timing = manifest[VOLATILE_KEY]
    return Report(
        model=model.name,
        target=target,
        changed=changed,
        derive_seconds=timing["derive_seconds"],
        emit_seconds=timing["emit_seconds"],
        instructions={n: f.n_instructions() for n, f in functions.items()},
    )
