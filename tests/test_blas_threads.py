"""The command line and the worker processes run BLAS on one thread."""

from __future__ import annotations

import os
import subprocess
import sys


def test_the_command_line_limits_blas_to_one_thread() -> None:
    probe = ("import sys\n"
             "from threadpoolctl import threadpool_info\n"
             "from juggler.cli import main\n"
             "sys.argv = ['juggler', 'params', '--json']\n"
             "try:\n"
             "    main(standalone_mode=False)\n"
             "finally:\n"
             "    print([i['num_threads'] for i in threadpool_info()], file=sys.stderr)\n")
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    threads = eval(done.stderr.strip().splitlines()[-1])  # a list of ints, printed above
    assert threads and all(n == 1 for n in threads), threads


def test_a_worker_task_limits_blas_to_one_thread() -> None:
    """A task as a worker process runs it (loky or Dask): through ``_indexed``, in a fresh
    interpreter whose pool has its default size (joblib's own limit depends on the cores)."""
    probe = ("import sys\n"
             "from threadpoolctl import threadpool_info\n"
             "from juggler.experiments.parallel import _indexed\n"
             "def pool(): return [i['num_threads'] for i in threadpool_info()]\n"
             "print(pool(), _indexed(pool, 0)[1], file=sys.stderr)\n")
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                          timeout=120, env={**os.environ, "OPENBLAS_NUM_THREADS": "2"})
    assert done.returncode == 0, done.stderr
    before, _, after = done.stderr.strip().splitlines()[-1].partition("] ")
    assert "2" in before, done.stderr  # the default pool, before the task
    assert eval(after) == [1] * len(eval(after)) and eval(after), done.stderr
