"""beavis-gs: the ground station for BEAVIS, the balloon-enabled aerial vehicle."""

import os

# One BLAS thread: the flight core's arrays are tiny, and OpenBLAS's worker threads spin while
# idle; in a real-time-priority flight process a spinning thread holds a core for a whole
# scheduler quantum (100 ms) and the 100 Hz loop misses ticks. Set before anything imports numpy.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
