"""A model named on the command line or in settings: a generated model's name, or a model
file generated on first use into the cache (:func:`load_from`)."""

from __future__ import annotations

import hashlib
from pathlib import Path

from .clib import cache_dir
from .model import GENERATED_ROOT, GeneratedModel, load


def generated_models(generated_root: Path = GENERATED_ROOT) -> tuple[str, ...]:
    """The names of the models generated in ``generated_root``."""
    return tuple(
        sorted(p.name for p in Path(generated_root).iterdir() if (p / "manifest.json").is_file())
    )


def is_model_file(spec: str | Path) -> bool:
    """Whether a model spec (:func:`load_from`) names a model file rather than a model."""
    return str(spec).endswith(".toml")


def name_problem(spec: str) -> str | None:
    """Why ``spec``, not a model file's name, names no generated model; None if it does."""
    if spec in generated_models():
        return None
    return (
        f"{spec!r}: no generated model of that name ({', '.join(generated_models())}); "
        "a model file's name ends in .toml"
    )


def load_from(spec: str | Path | None = None) -> GeneratedModel:
    """The model ``spec`` names: None, the default model; a generated model's name (in
    generated/); or a model file (``*.toml``), generated on first use into the compile cache
    (``$BIOGAIT_CACHE/models/<hash of the file and the generator>/``) and loaded from there.
    A bad model file raises its one-line ModelFileError; an unknown name a ValueError."""
    if spec is None:
        return load()
    if not is_model_file(spec):
        problem = name_problem(str(spec))
        if problem:
            raise ValueError(problem)
        return load(str(spec))
    from .codegen.emit import generator_hash, regenerate
    from .codegen.model_file import load_model

    path = Path(spec)
    description = load_model(path)
    key = hashlib.sha256(path.read_bytes() + generator_hash().encode()).hexdigest()[:16]
    root = cache_dir() / "models" / key
    if not (root / description.name / "manifest.json").is_file():
        root.mkdir(parents=True, exist_ok=True)
        regenerate(path, root)
    return load(description.name, root)
