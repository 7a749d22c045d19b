"""biogait: model-based simulation and optimization of human walking.

Subpackages (one folder each in the source tree): ``biogait.codegen`` (the generator),
``biogait.generated`` (its output), ``biogait.controller``, ``biogait.optimize``.
Runtime access to a generated model: :func:`biogait.model.load`.
"""

__version__ = "0.1.0"
