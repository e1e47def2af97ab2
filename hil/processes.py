"""The CPUs this process may run on: the size of a sweep's local pool, and whether a run has a
core to spare for a worker process."""

import os


def usable_cpus() -> int:
    """CPUs in this process's affinity mask (``os.cpu_count()`` where there is none), >= 1."""
    affinity = getattr(os, "sched_getaffinity", None)
    return len(affinity(0)) if affinity is not None else os.cpu_count() or 1
