"""One OpenBLAS thread per process, set before numpy is first imported (the command imports
this module before any that imports numpy; an OPENBLAS_NUM_THREADS already set is kept).

numpy's OpenBLAS otherwise starts a thread per core for a matrix product and keeps it
spinning after each: the loops' products are small and gain nothing from it, and on a
process pool the spinning threads take the other workers' cores (a push sweep on two
workers ran no faster than on one; docs/performance.md)."""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
