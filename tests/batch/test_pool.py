"""trajik.batch.pool: a worker that dies fails its jobs, never the batch; orphans exit."""

import os
import subprocess
import sys
import textwrap
import time
from concurrent.futures import ProcessPoolExecutor

from trajik.batch.pool import _DIED, _NOT_RUN, gather
from trajik.batch.progress import Progress


def die_on_one(k):
    if k == 1:
        os._exit(9)  # as SIGKILL or the OOM killer would: no exception, no result
    time.sleep(0.2)
    return k


def test_a_dead_worker_fails_its_jobs_and_the_others_are_not_run():
    items = list(range(6))
    with ProcessPoolExecutor(1) as pool:
        out = gather(pool, die_on_one, items, [f"j{k}" for k in items],
                     Progress(len(items), "1 worker", enabled=False))
    assert len(out) == len(items)  # (a BrokenProcessPool from submit was a traceback)
    assert out[0].value == 0 and out[0].ok and out[0].finished
    assert out[1].error == _DIED and not out[1].finished
    assert {a.error for a in out[2:]} <= {_DIED, _NOT_RUN} and all(not a.ok for a in out[2:])
    assert not any(a.finished for a in out[2:])  # (the pool's reason, not the jobs': exit 3)


ORPHAN = textwrap.dedent("""
    import os, sys
    from trajik.batch.pool import init_worker
    from concurrent.futures import ProcessPoolExecutor
    pool = ProcessPoolExecutor(1, initializer=init_worker)
    print(pool.submit(os.getpid).result(), flush=True)
    os.kill(os.getpid(), 9)  # the parent dies at once, its pool not shut down
""")


def test_a_worker_exits_when_its_parent_is_killed(tmp_path):
    env = {**os.environ, "PYTHONPATH": "src"}
    done = subprocess.run([sys.executable, "-c", ORPHAN], capture_output=True, text=True,
                          env=env, timeout=300)
    worker = int(done.stdout.split()[0])
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        try:
            os.kill(worker, 0)
        except ProcessLookupError:
            return
        time.sleep(0.1)
    os.kill(worker, 9)  # (what was left before: an idle orphan, for ever)
    raise AssertionError(f"worker {worker} outlived its killed parent by 10 s")
