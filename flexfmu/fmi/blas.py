"""One BLAS thread in every FMU by default.

numpy's and scipy's OpenBLAS start a thread per core. In a co-simulation each FMU's matrix work is
small and the other core is usually busy (another FMU, a sweep's second worker), where threads
that wait for each other cost more than they give (docs/benchmarks.md). After a model's initialization (when its numerical libraries are loaded), the
FMU limits every loaded BLAS to FLEXFMU_BLAS_THREADS threads (default 1; 0 leaves them as they are)
through threadpoolctl. The limit is process-wide, so it also holds for a Python host's own numpy.
"""

from __future__ import annotations

import os
import sys

ENVIRONMENT_VARIABLE = "FLEXFMU_BLAS_THREADS"


def threads() -> int:
    """The BLAS threads asked for by FLEXFMU_BLAS_THREADS (default 1); 0 means leave them alone."""
    text = os.environ.get(ENVIRONMENT_VARIABLE, "1").strip() or "1"
    try:
        n = int(text)
    except ValueError:
        n = -1
    if n < 0:
        raise ValueError(
            f"{ENVIRONMENT_VARIABLE}={text!r}: give a number of BLAS threads (1 or more), "
            "or 0 to leave them as they are"
        )
    return n


def limit() -> None:
    """Limit the BLAS libraries loaded so far (none loaded, nothing to do: threadpoolctl not even imported)."""
    n = threads()
    if n == 0 or not ({"numpy", "scipy"} & set(sys.modules)):
        return
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=n, user_api="blas")
