"""Pin the math libraries' thread pools before numpy or torch is imported (a benchmark's figures are per
thread count): `pin_threads(n)` at the top of a bench script, then the imports."""

import os

THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def pin_threads(threads: int) -> None:
    for variable in THREAD_VARIABLES:
        os.environ[variable] = str(threads)
