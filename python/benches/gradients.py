"""SH values and surface gradients beside sphericart: nanoseconds per direction of
sphericart.SphericalHarmonics(L).compute_with_gradients (its normalized real SH), sfr.Basis("sh", L).gradient
(values and gradients) and sfr.Basis("sh", L).eval (values only, for scale), at n random unit directions,
float64 and float32.

    python python/benches/gradients.py [--n 100000] [--repeats 11]     (sfr and sphericart==2.0.4 installed)

The measurement runs twice, each time in a fresh subprocess: once with the environment as it is (sphericart's
OpenMP default: one thread per core unless OMP_NUM_THREADS is set) and once with OMP_NUM_THREADS=1 (OpenMP reads
it when its runtime starts, hence the subprocess). Within a run the three calls alternate, each repeat calling
each once, and the best of the repeats is kept; the run also records process CPU time over wall time of each
call (1.0: one thread busy). Every call allocates its outputs, as both libraries' Python APIs do; the "output
floor" column is numpy allocating and writing arrays of that size (np.ones), timed in the same alternation.
Prints a Markdown table, then the machine.
"""

import argparse
import json
import os
import platform
import subprocess
import sys
import time

import numpy as np

DEGREES = (2, 4, 6, 8, 10)
DTYPES = ("float64", "float32")


def directions(n, dtype):
    d = np.random.default_rng(0).normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return np.ascontiguousarray(d.astype(dtype))


def timed(f):
    """(wall seconds, process CPU seconds) of one call."""
    c, t = time.process_time(), time.perf_counter()
    f()
    return time.perf_counter() - t, time.process_time() - c


def measure(n, repeats):
    """One run: every degree and dtype, the three calls alternating; best wall time of `repeats` per call."""
    import sphericart

    import sfr

    rows = []
    for dtype in DTYPES:
        dirs = directions(n, dtype)
        for degree in DEGREES:
            sc = sphericart.SphericalHarmonics(degree)
            basis = sfr.Basis("sh", degree)
            calls = {
                "sphericart": lambda: sc.compute_with_gradients(dirs),
                "sfr_gradient": lambda: basis.gradient(dirs),
                "sfr_eval": lambda: basis.eval(dirs),
                # the floor of both gradient calls: allocating and writing their outputs once
                "floor": lambda: (np.ones((n, len(basis)), dtype), np.ones((n, 3, len(basis)), dtype)),
            }
            for f in calls.values():  # warm: first-touch of the allocator, thread pools
                f()
            best = {k: (np.inf, 0.0) for k in calls}
            for _ in range(repeats):
                for k, f in calls.items():
                    wall, cpu = timed(f)
                    if wall < best[k][0]:
                        best[k] = (wall, cpu)
            rows.append(
                {
                    "degree": degree,
                    "dtype": dtype,
                    **{f"{k}_ns": 1e9 * w / n for k, (w, _) in best.items()},
                    **{f"{k}_cpu": c / w for k, (w, c) in best.items()},
                }
            )
            del sc
    return {
        "rows": rows,
        "omp_threads": sphericart.SphericalHarmonics(1)._omp_num_threads,
        "batch_level": sfr.Basis("sh", 2).batch_level,
    }


def run_child(n, repeats, omp):
    env = dict(os.environ)
    if omp is not None:
        env["OMP_NUM_THREADS"] = str(omp)
    out = subprocess.run(
        [sys.executable, __file__, "--child", "--n", str(n), "--repeats", str(repeats)],
        env=env,
        check=True,
        capture_output=True,
        text=True,
    )
    return json.loads(out.stdout)


def cpu_model():
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return platform.processor() or "unknown"
    fields = dict(line.split(":", 1) for line in out.splitlines() if ":" in line)
    get = lambda k: fields.get(k, "?").strip()  # noqa: E731
    return f"{get('Model name')}, {get('CPU(s)')} CPUs, L2 {get('L2 cache')}, L3 {get('L3 cache')}"


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--n", type=int, default=100_000)
    p.add_argument("--repeats", type=int, default=11)
    p.add_argument("--child", action="store_true")
    args = p.parse_args()
    if args.child:
        print(json.dumps(measure(args.n, args.repeats)))
        return

    from importlib.metadata import version

    load = os.getloadavg()[0]
    default = run_child(args.n, args.repeats, None)
    single = run_child(args.n, args.repeats, 1)
    load = (load, os.getloadavg()[0])
    t_def, t_one = default["omp_threads"], single["omp_threads"]
    print(
        f"| L | dtype | output floor | sfr eval | sfr gradient | sphericart, {t_def} threads | sphericart / sfr | "
        f"sfr gradient | sphericart, {t_one} thread | sphericart / sfr |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for a, b in zip(default["rows"], single["rows"]):
        assert (a["degree"], a["dtype"]) == (b["degree"], b["dtype"])
        print(
            f"| {a['degree']} | {a['dtype']} | {a['floor_ns']:.1f} | {a['sfr_eval_ns']:.1f} | {a['sfr_gradient_ns']:.1f} | "
            f"{a['sphericart_ns']:.1f} | {a['sphericart_ns'] / a['sfr_gradient_ns']:.2f} | "
            f"{b['sfr_gradient_ns']:.1f} | {b['sphericart_ns']:.1f} | {b['sphericart_ns'] / b['sfr_gradient_ns']:.2f} |"
        )
    print()
    print(
        f"ns per direction, n = {args.n} random unit directions, best of {args.repeats} alternating repeats; "
        "columns 3-7 from the run with OpenMP's default threads, 8-10 from the run with OMP_NUM_THREADS=1; each "
        "ratio against sfr gradient of the same run (> 1: sfr faster); output floor: numpy allocating and writing "
        "arrays of the gradient calls' output size (values and gradients)"
    )
    spread = lambda run, k: f"{min(r[k] for r in run['rows']):.2f}-{max(r[k] for r in run['rows']):.2f}"  # noqa: E731
    for name, run in (("default", default), ("OMP_NUM_THREADS=1", single)):
        print(
            f"CPU time / wall time of the best calls, {name} run: sfr gradient {spread(run, 'sfr_gradient_cpu')}, "
            f"sfr eval {spread(run, 'sfr_eval_cpu')}, sphericart {spread(run, 'sphericart_cpu')}"
        )
    print(
        f"machine: {cpu_model()}; sfr batch level {default['batch_level']}; "
        f"1-minute load average {load[0]:.2f} before, {load[1]:.2f} after"
    )
    print(
        f"python {platform.python_version()}, numpy {np.__version__}, sphericart {version('sphericart')}, "
        f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', 'unset')} in the default run"
    )


if __name__ == "__main__":
    main()
