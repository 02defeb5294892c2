#!/usr/bin/env python3
"""What tracing through the Python module costs on top of the C++ trace (median of --reps runs).

    clrt rays assets/cache/dragon_871k.obj --kind camera --width 1000 --height 1000 -o /tmp/r.bin
    PYTHONPATH=build/python /usr/bin/python3 python/bench_module.py assets/cache/dragon_871k.obj /tmp/r.bin

For each way of passing the rays it prints the wall time of the Python call and the module's
split of it (clrt.Device.timings): pack (origins, directions, tmin, tmax into the 32-byte
records the tracer reads), call (the C++ Device::closest or any call; kernel: the tracer's own
time within it; the call writes the five Hits arrays itself); what is left is argument conversion,
allocation and Python. --clrt BINARY also runs `clrt trace --reps` on the same rays. Nothing is
asserted: the figures depend on the machine and its load.
"""
import argparse
import re
import statistics
import subprocess
import tempfile
import time

import numpy as np

import clrt


def measure(label, call, device, reps):
    wall, parts = [], []
    for _ in range(reps):
        start = time.perf_counter()
        call()
        wall.append((time.perf_counter() - start) * 1e3)
        parts.append(device.timings())
    med = {k: statistics.median(p[k] for p in parts) for k in ("pack_ms", "call_ms", "kernel_ms")}
    total = statistics.median(wall)
    other = total - med["pack_ms"] - med["call_ms"]
    print(f"{label:<34} {total:9.1f} {med['pack_ms']:8.1f} {med['call_ms']:8.1f} {med['kernel_ms']:8.1f} "
          f"{other:8.1f}")


def numpy_cost(label, call, reps):
    times = []
    for _ in range(reps):
        start = time.perf_counter()
        call()
        times.append((time.perf_counter() - start) * 1e3)
    print(f"  numpy alone: {label:<40} {statistics.median(times):8.1f} ms")


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("scene")
    parser.add_argument("rays", nargs="?", help="a ray file (default: the scene's 1000x1000 camera rays)")
    parser.add_argument("--device", default="host")
    parser.add_argument("--reps", type=int, default=5)
    parser.add_argument("--clrt", help="the clrt binary, to time `clrt trace --reps` on the same rays")
    args = parser.parse_args()

    start = time.perf_counter()
    scene = clrt.Scene.load(args.scene)
    print(f"scene {args.scene}: loaded and built in {time.perf_counter() - start:.2f} s")
    rays = np.fromfile(args.rays, dtype="<f4").reshape(-1, 8) if args.rays else scene.camera_rays(1000, 1000)
    n = len(rays)
    origins, directions = np.ascontiguousarray(rays[:, 0:3]), np.ascontiguousarray(rays[:, 4:7])
    tmin, tmax = np.ascontiguousarray(rays[:, 3]), np.ascontiguousarray(rays[:, 7])
    device = clrt.Device(args.device)
    print(f"{n} rays on {device.name}; median of {args.reps} after a warm-up pass, ms")
    scene.intersect_rays(rays, device=device)  # warm-up: scene upload, kernel build, page faults

    print(f"{'':<34} {'wall':>9} {'pack':>8} {'call':>8} {'kernel':>8} {'other':>8}")
    measure("intersect_rays, (N, 8) float32", lambda: scene.intersect_rays(rays, device=device), device, args.reps)
    measure("intersect, float32 contiguous", lambda: scene.intersect(origins, directions, tmin, tmax, device=device),
            device, args.reps)
    measure("intersect, scalar tmin, tmax", lambda: scene.intersect(origins, directions, device=device),
            device, args.reps)
    o64, d64 = origins.astype(np.float64), directions.astype(np.float64)
    measure("intersect, float64 (converted)", lambda: scene.intersect(o64, d64, tmin, tmax, device=device),
            device, args.reps)
    ov, dv, tv0, tv1 = rays[:, 0:3], rays[:, 4:7], rays[:, 3], rays[:, 7]
    measure("intersect, strided views (copied)", lambda: scene.intersect(ov, dv, tv0, tv1, device=device),
            device, args.reps)
    measure("occluded_rays, (N, 8) float32", lambda: scene.occluded_rays(rays, device=device), device, args.reps)
    measure("occluded, float32 contiguous", lambda: scene.occluded(origins, directions, tmin, tmax, device=device),
            device, args.reps)
    numpy_cost("float64 (N, 3) -> float32, twice", lambda: (o64.astype(np.float32), d64.astype(np.float32)),
               args.reps)
    numpy_cost("strided views -> contiguous, four", lambda: [np.ascontiguousarray(a) for a in (ov, dv, tv0, tv1)],
               args.reps)
    numpy_cost("packing the records with numpy", lambda: np.concatenate(
        [origins, tmin[:, None], directions, tmax[:, None]], axis=1), args.reps)

    if args.clrt:
        with tempfile.TemporaryDirectory() as tmp:
            path = args.rays
            if not path:
                path = f"{tmp}/rays.bin"
                rays.tofile(path)
            out = subprocess.run([args.clrt, "trace", args.scene, "--rays", path, "--hits", f"{tmp}/hits.bin",
                                  "--device", args.device, "--reps", str(args.reps)],
                                 capture_output=True, text=True, check=True).stdout
            found = re.search(r"trace median ([0-9.]+) ms", out)
            print(f"clrt trace --reps {args.reps} (same rays): trace median {found.group(1) if found else '?'} ms")


if __name__ == "__main__":
    main()
