"""The per-sample condition bits the compiled loop writes, and its divergence threshold.

The loop (:mod:`trajik._kernels.loop`) and the law (:mod:`trajik._kernels.laws`) set them; the
run (:mod:`trajik.integration`) turns runs of set bits into events.
"""

from __future__ import annotations

FLAG_SINGULAR = 1  # the generalised inverse failed (exactly singular)
FLAG_NEAR_SINGULAR = 2  # smallest singular value below the scheme's threshold
FLAG_GIMBAL = 4  # Euler-angle representation singular
FLAG_VELOCITY_LIMIT = 8  # joint velocity scaled to honour its limit
FLAG_BAND = 16  # integrated with the singular-passage velocity
FLAG_NO_ROOT = 32  # singular passage: no real root, the vertex was taken
FLAG_LIMIT = 64  # some joint or linear limit violated (negative slack)
FLAG_OVERSPEED = 128  # some |qd| above its velocity limit
FLAG_TASK_ERROR = 256  # ||e|| above the run's error tolerance
FLAG_JUMP = 512  # (at the first sample not written) the step to it threw the joints

DIVERGE_RATE = 1e6  # |qd| (rad/s or m/s) beyond which the run is declared diverged
