"""Probes per second of fitting many light probes: sfr.fit_probes (one call), sfr.fit one probe at a time, a numpy
implementation (scipy's SH, numpy's lstsq with every probe as a right-hand side), and sfr.cluster.fit_probes on a
Dask LocalCluster of 2 worker processes x 1 thread, with the share of the cluster's time not spent fitting.

    python python/benches/probes.py            (the sfr package and dask[distributed] installed)

Then the cost Dask adds per task: the same job in tasks of 1 and of 16 probes.

Probes are equirect maps of 3 channels (random values: the cost does not depend on them), least squares with
pixel solid angles as weights.
"""

import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))
from conftest import real_sh_scipy  # noqa: E402

import sfr  # noqa: E402
import sfr.cluster  # noqa: E402


def equirect(w, h):
    """Pixel centres and solid angles of a w x h equirect map (sfr's Blender convention is irrelevant here)."""
    theta = np.pi * (np.arange(h) + 0.5) / h
    phi = 2 * np.pi * (np.arange(w) + 0.5) / w
    tt, pp = np.meshgrid(theta, phi, indexing="ij")
    dirs = np.stack([np.sin(tt) * np.cos(pp), np.sin(tt) * np.sin(pp), np.cos(tt)], axis=-1).reshape(-1, 3)
    edges = np.cos(np.pi * np.arange(h + 1) / h)
    weights = np.repeat((edges[:-1] - edges[1:]) * 2 * np.pi / w, w)
    return dirs, weights


def best(runs, f):
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return min(times)


def numpy_fit(dirs, weights, values, degree):
    sw = np.sqrt(weights)
    a = real_sh_scipy(degree, dirs) * sw[:, None]
    p, n, c = values.shape
    rhs = (values * sw[None, :, None]).transpose(1, 0, 2).reshape(n, p * c)
    return np.linalg.lstsq(a, rhs, rcond=None)[0]


def main():
    from distributed import Client, LocalCluster

    print("| probe | SH degree | probes | sfr.fit_probes /s | sfr.fit one at a time /s | numpy lstsq /s | Dask 2x1 /s | Dask time not fitting |")
    print("|---|---|---|---|---|---|---|---|")
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=40) as cluster, Client(cluster) as client:
        for w, h, probes in [(64, 32, 2048), (256, 128, 256)]:
            dirs, weights = equirect(w, h)
            values = np.random.default_rng(0).uniform(size=(probes, w * h, 3))
            for degree in (2, 8):
                opts = {"family": "sh", "degree": degree}
                batch = best(3, lambda: sfr.fit_probes(dirs, values, weights, **opts))
                some = values[: min(probes, 64)]
                single = best(2, lambda: [sfr.fit(dirs, v, weights, **opts) for v in some]) * probes / len(some)
                np_time = best(2, lambda: numpy_fit(dirs, weights, values, degree))
                sfr.cluster.fit_probes(client, dirs, values, weights, **opts)  # warm: each worker's fitter
                client.get_task_stream()  # clears nothing; the stream below starts now
                with distributed.get_task_stream(client) as ts:
                    t = time.perf_counter()
                    sfr.cluster.fit_probes(client, dirs, values, weights, **opts)
                    wall = time.perf_counter() - t
                busy = sum(
                    s["stop"] - s["start"] for task in ts.data for s in task["startstops"] if s["action"] == "compute"
                )
                idle = 1.0 - busy / (2 * wall)
                print(
                    f"| {w}x{h} | {degree} | {probes} | {probes / batch:.0f} | {probes / single:.0f} | "
                    f"{probes / np_time:.0f} | {probes / wall:.0f} | {100 * idle:.0f} % |"
                )
        # Dask's cost per task: the same job (256x128, degree 8) in tasks of 1 and of 16 probes; the extra wall
        # time over the extra tasks
        dirs, weights = equirect(256, 128)
        values = np.random.default_rng(0).uniform(size=(256, 256 * 128, 3))
        opts = {"family": "sh", "degree": 8}
        sfr.cluster.fit_probes(client, dirs, values, weights, **opts)
        walls = {}
        for per_task in (1, 16):
            walls[per_task] = best(
                3, lambda: sfr.cluster.fit_probes(client, dirs, values, weights, probes_per_task=per_task, **opts)
            )
        print()
        print(
            f"Dask cost per task (256x128, SH 8, 256 probes): tasks of 1 {walls[1]:.2f} s, of 16 {walls[16]:.2f} s: "
            f"{1e3 * (walls[1] - walls[16]) / (256 - 16):.1f} ms per extra task"
        )


if __name__ == "__main__":
    import distributed

    main()
