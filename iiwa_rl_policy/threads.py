"""One intra-op thread per process unless the environment says otherwise.

The networks are small, and a second torch/BLAS thread beside a busy core only fights the
run on the other core: a 200-step SAC run was 86 times slower with two (73.6 s against
0.85 s, measured both ways in one run). Stdlib only, so it can run before anything imports
torch: the ``iiwa-rl`` entry point, the test session and a study's trainers use it.
"""

from __future__ import annotations

import os
from typing import MutableMapping

#: The variables that set torch's and the BLAS libraries' thread counts, at one thread.
THREAD_ENV = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}


def one_thread_default(environ: MutableMapping[str, str] = os.environ) -> None:
    """Set each of :data:`THREAD_ENV` to one thread where ``environ`` does not set it already
    (the processes started from here inherit it)."""
    for var, value in THREAD_ENV.items():
        environ.setdefault(var, value)


__all__ = ["THREAD_ENV", "one_thread_default"]
