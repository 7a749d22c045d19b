"""The model generator: model files → SymPy derivation → CasADi functions and C code.

Pipeline: :mod:`.model_file` (validated model description) → :mod:`.derive` (SymPy
equations of motion) → :mod:`.casadi_functions` (CSE, CasADi graph of the public
contract) → :mod:`.emit` (``generated/<model>/``).
"""
