"""Many probes on a Dask cluster: the job of :func:`sfr.fit_probes`, split into tasks of whole probes.

The direction set (and its weights) goes to every worker once (``Client.scatter(..., broadcast=True)``); each
task carries a block of probes' values and returns their expansions (pickled through the model's exact JSON).
A worker process builds the :class:`sfr.ProbeFitter` of a direction set once and keeps it for the tasks that
follow, so a task costs its probes' matrix product, not a new factorization. A probe's coefficients do not
depend on the block it is fitted in, so the result is the single-machine result bit for bit.

Dask's scheduler reschedules the tasks of a worker that dies (up to ``distributed.scheduler.allowed-failures``
deaths per task, 3 by default): the job survives, the lost tasks run again elsewhere. Requires ``dask[distributed]``,
which sfr itself does not depend on.

Example (a ``LocalCluster`` on one machine; a real cluster's ``Client`` works the same)::

    from dask.distributed import Client, LocalCluster
    import sfr.cluster
    with LocalCluster(n_workers=4, threads_per_worker=1) as cluster, Client(cluster) as client:
        fits = sfr.cluster.fit_probes(client, dirs, values, weights, family="sh", degree=8)
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ._errors import ArrayError
from ._sfr import Expansion, ProbeFitter

__all__ = ["default_probes_per_task", "fit_probes"]

#: Values per task of :func:`default_probes_per_task`, in bytes: 10 probes of 256x128x3 float64, on which Dask's
#: cost per task (about 8 ms, ``python/benches/probes.py``) is about a tenth of the fit (docs/SCALING.md).
TASK_BYTES = 8 << 20

# per worker process: the fitters of the direction sets seen, by token (a few: jobs rarely mix many sets)
_FITTERS: dict[str, ProbeFitter] = {}
_MAX_FITTERS = 4


def _fitter(token: str, dirs: np.ndarray, weights: np.ndarray | None, options: dict[str, Any]) -> ProbeFitter:
    fitter = _FITTERS.get(token)
    if fitter is None:
        fitter = ProbeFitter(dirs, weights, **options)
        if len(_FITTERS) >= _MAX_FITTERS:
            _FITTERS.pop(next(iter(_FITTERS)))
        _FITTERS[token] = fitter
    return fitter


def _fit_block(
    token: str, dirs: np.ndarray, weights: np.ndarray | None, options: dict[str, Any], values: np.ndarray
) -> list[Expansion]:
    return _fitter(token, dirs, weights, options).fit(values)


def default_probes_per_task(n_probes: int, bytes_per_probe: int, threads: int) -> int:
    """Probes per task: about :data:`TASK_BYTES` of values, but at least two tasks per worker thread when the
    job allows (so that a lost worker's share is spread, and no thread idles at the end)."""
    by_size = max(1, TASK_BYTES // max(1, bytes_per_probe))
    by_balance = max(1, math.ceil(n_probes / (2 * max(1, threads))))
    return max(1, min(by_size, by_balance))


def fit_probes(
    client: Any,
    dirs: Any,
    values: Any,
    weights: Any = None,
    *,
    probes_per_task: int | None = None,
    **options: Any,
) -> list[Expansion]:
    """:func:`sfr.fit_probes` on the workers of a ``dask.distributed.Client``: ``values`` (n_probes, n) or
    (n_probes, n, channels) split into tasks of ``probes_per_task`` probes (default
    :func:`default_probes_per_task`); ``options`` are those of :func:`sfr.fit_probes` (family, degree, method,
    regularization, window, window_strength). Returns one expansion per probe, in order, equal to
    :func:`sfr.fit_probes` on one machine. Errors of the fit are raised as there (the first failed task's)."""
    from dask.base import tokenize

    dirs = np.ascontiguousarray(dirs, dtype=np.float64)
    values = np.ascontiguousarray(values, dtype=np.float64)
    if weights is not None:
        weights = np.ascontiguousarray(weights, dtype=np.float64)
    if values.ndim not in (2, 3):
        # the local call's error, before anything is sent (and without factoring the fit here)
        raise ArrayError(f"values must have shape (n_probes, n) or (n_probes, n, channels), not {values.shape}")
    n_probes = values.shape[0]
    if n_probes == 0:
        return []
    if probes_per_task is None:
        threads = sum(client.nthreads().values()) or 1
        probes_per_task = default_probes_per_task(n_probes, values[0].nbytes, threads)
    if probes_per_task < 1:
        raise ValueError(f"probes_per_task must be at least 1, not {probes_per_task}")
    token = tokenize(dirs, weights, sorted(options.items()))
    dirs_f = client.scatter(dirs, broadcast=True, hash=False)
    weights_f = None if weights is None else client.scatter(weights, broadcast=True, hash=False)
    futures = [
        client.submit(
            _fit_block,
            token,
            dirs_f,
            weights_f,
            options,
            values[start : start + probes_per_task],
            key=f"sfr-fit-probes-{token}-{start}",
        )
        for start in range(0, n_probes, probes_per_task)
    ]
    fits: list[Expansion] = []
    for block in client.gather(futures):
        fits.extend(block)
    return fits
