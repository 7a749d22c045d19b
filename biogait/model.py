"""Runtime access to a generated model: its manifest, parameter vector and CasADi functions.

    >>> from biogait.model import load
    >>> model = load()                      # the default model, amini2025
    >>> M = model["mass_matrix"](q, model.default_parameters)

Nothing here derives anything: the functions are loaded from ``generated/<name>/``.
"""

from __future__ import annotations

import copy
import json
from functools import cached_property
from pathlib import Path

import casadi as ca
import numpy as np

import biogait.codegen
import biogait.generated

GENERATED_ROOT = Path(biogait.generated.__file__).resolve().parent
MODELS_DIR = Path(biogait.codegen.__file__).resolve().parent / "models"
DEFAULT_MODEL = "amini2025"


def model_file(name: str = DEFAULT_MODEL) -> Path:
    """The shipped model file of that name."""
    return MODELS_DIR / f"{name}.toml"


class GeneratedModel:
    """A model in ``generated/<name>/``. Index it by function name to get the
    ``casadi.Function`` (loaded once)."""

    def __init__(self, folder: Path):
        self.folder = Path(folder)
        manifest_path = self.folder / "manifest.json"
        if not manifest_path.exists():
            raise FileNotFoundError(
                f"{manifest_path}: no generated model here (run `biogait regenerate`)"
            )
        self.manifest = json.loads(manifest_path.read_text())
        self.name: str = self.manifest["model"]
        self.coordinates: list[str] = self.manifest["coordinates"]
        self.actuated: list[str] = self.manifest["actuated"]
        self.unactuated: list[str] = self.manifest["unactuated"]
        self.point_names: list[str] = [pt["name"] for pt in self.manifest["points"]]
        self.parameter_names: list[str] = [par["name"] for par in self.manifest["parameters"]]
        self.default_parameters = np.array([par["default"] for par in self.manifest["parameters"]])
        self._functions: dict[str, ca.Function] = {}

    @property
    def n_coordinates(self) -> int:
        return len(self.coordinates)

    @cached_property
    def actuated_index(self) -> np.ndarray:
        return np.array([self.coordinates.index(c) for c in self.actuated])

    @cached_property
    def unactuated_index(self) -> np.ndarray:
        return np.array([self.coordinates.index(c) for c in self.unactuated])

    @cached_property
    def tilt_index(self) -> int:
        """Index in q of the floating base's rotation (the pelvis tilt; rad,
        counter-clockwise, with x forward and y up)."""
        return self.coordinates.index(self.manifest["base"]["rotation"])

    @cached_property
    def forward_index(self) -> int:
        """Index in q of the floating base's forward translation (pelvis tx; m, + forward)."""
        return self.coordinates.index(self.manifest["base"]["x"])

    @cached_property
    def height_index(self) -> int:
        """Index in q of the floating base's vertical translation (pelvis ty; m, + up)."""
        return self.coordinates.index(self.manifest["base"]["y"])

    def parameters(self, overrides: dict[str, float] | None = None) -> np.ndarray:
        """The default parameter vector with some entries replaced by name."""
        p = self.default_parameters.copy()
        for name, value in (overrides or {}).items():
            if name not in self.parameter_names:
                raise KeyError(f"{self.name}: no parameter {name!r}")
            p[self.parameter_names.index(name)] = value
        return p

    @property
    def sphere_indices(self) -> tuple[int, ...]:
        """The model points that are contact spheres (those with a radius), by index."""
        return tuple(i for i, pt in enumerate(self.manifest["points"]) if pt["radius"] is not None)

    @property
    def push_index(self) -> int | None:
        """The model point that takes a push (the model file's ``roles.push``), if any."""
        push = (self.manifest.get("roles") or {}).get("push")
        return None if push is None else self.point_names.index(push)

    @property
    def point_radii(self) -> np.ndarray:
        """Each model point's contact-sphere radius (m) in the default parameter vector; NaN
        for a point that is not a sphere."""
        return np.array(
            [
                self.default_parameters[self.parameter_names.index(f"{pt['name']}.radius")]
                if pt["radius"] is not None
                else np.nan
                for pt in self.manifest["points"]
            ]
        )

    def with_parameters(self, parameters) -> GeneratedModel:
        """This model with ``parameters`` (a full parameter vector) as its defaults, e.g. a
        subject's (:func:`~.anthropometry.subject_model`); the functions are shared."""
        parameters = np.asarray(parameters, dtype=float)
        if parameters.shape != self.default_parameters.shape:
            raise ValueError(
                f"{self.name}: {parameters.size} parameters, not {self.default_parameters.size}"
            )
        other = copy.copy(self)
        other.default_parameters = parameters
        return other

    def __getitem__(self, function: str) -> ca.Function:
        if function not in self._functions:
            if function not in self.manifest["functions"]:
                raise KeyError(f"{self.name}: no generated function {function!r}")
            self._functions[function] = ca.Function.load(str(self.folder / f"{function}.casadi"))
        return self._functions[function]

    @property
    def c_source(self) -> Path:
        return self.folder / f"{self.name}.c"


def load(name: str = DEFAULT_MODEL, generated_root: Path = GENERATED_ROOT) -> GeneratedModel:
    """Load ``generated_root/<name>/``."""
    return GeneratedModel(Path(generated_root) / name)
