"""Short scripts that use the library, each run as ``python -m biogait.examples.NAME``
and by tests/test_examples.py: a pushed walk, a small-mesh gait optimization, a custom
objective term, a new subject, a stability analysis, and the FMU walked through FMPy; and a
C program and a CMake project that link the compiled model."""
