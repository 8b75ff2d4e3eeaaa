"""Task quantities over a batch of states: the compiled loop behind ``Task.evaluate``.

Not the integration loop (:mod:`trajik._kernels.loop`): a batch evaluates the chain and the task
map once per state, with calls rather than inlined code.
"""

from __future__ import annotations

import numpy as np

from trajik._kernels.borrow import borrowed, kernel_ready
from trajik._kernels.chain import evaluate_into
from trajik._kernels.jit import kernel
from trajik._kernels.tasks import task_dims, task_eval


def task_batch(chain, task, Q, QD, XREF):
    """Task value, error, Jacobian and drift for a batch of states (N, dof).

    Returns ``X (N, nx), E (N, m), JT (N, m, dof), DR (N, m), DETT (N,)``. A plain function
    that allocates them and calls the compiled :func:`_task_batch`.
    """
    pos_rows, orient, iseq, rev, A, b = task
    N, dof = Q.shape
    nj = chain.axis.shape[0]
    m, nx = task_dims(pos_rows, orient, A)
    out = (np.empty((N, nx)), np.empty((N, m)), np.empty((N, m, dof)), np.empty((N, m)),
           np.empty(N))
    e = np.empty
    scratch = (e(nj), e(nj), e((nj, 3)), e((nj, 3)), e((3, 3)), e(3), e((6, nj)), e((6, dof)),
               e((6, nj)), e((6, dof)), e(6))
    c = kernel_ready
    _task_batch(tuple(c(a) for a in chain),
                c(pos_rows), orient, c(iseq), rev, c(A), c(b), c(Q), c(QD), c(XREF), out,
                scratch, True)
    return out


@kernel(fastmath={"contract"})
def _task_batch(chain, pos_rows, orient, iseq, rev, A, b, Q, QD, XREF, outputs, scratch,
                want_drift):
    """The loop of :func:`task_batch` (``outputs`` = its results, ``scratch`` its buffers).

    Per sample, the chain's :func:`~trajik._kernels.chain.evaluate_into` and the task's
    :func:`~trajik._kernels.tasks.task_eval`: calls, not inlined code (a batch is not the
    integration loop, and the singular passage compiles the same two).
    """
    fixed, axis, kind, coupling, offset = borrowed(chain)  # owned by the caller (see _run)
    pos_rows, iseq, A, b = borrowed(pos_rows), borrowed(iseq), borrowed(A), borrowed(b)
    Q, QD, XREF = borrowed(Q), borrowed(QD), borrowed(XREF)
    X, E, JT, DR, DETT = borrowed(outputs)
    theta, thetad, z, o, R, p, Jt6, J, Jdt, Jd, drift = borrowed(scratch)
    for n in range(Q.shape[0]):
        evaluate_into(fixed, axis, kind, coupling, offset, Q[n], QD[n], want_drift, theta,
                      thetad, z, o, R, p, Jt6, J, Jdt, Jd, drift)
        DETT[n] = task_eval(pos_rows, orient, iseq, rev, A, b, R, p, J, drift, Q[n], QD[n],
                            XREF[n], want_drift, X[n], E[n], JT[n], DR[n])
