#!/usr/bin/env python3
"""What a scene edit costs through the Python module: the edit and update(), then the next render.

    PYTHONPATH=build/python /usr/bin/python3 python/bench_edits.py assets/cache/dragon_871k.obj \\
        assets/scenes/swarm.json --reps 5

For each edit it prints the median ms of the edit call with update(), and of the render(320, 180)
after it, beside a render with no edit before it (each render on the same device; the camera edit
sets the view the renders without an edit see, so its two columns compare the same image). The edits:
the camera, a light, a material (where the module has set_material), the mesh's vertices (on the
first scene, moved by a millionth of their extent), an added mesh (a small tetrahedron) with an
instance of it; one instance transform and an added instance (on the second scene, the
10,000-instance swarm). Nothing is asserted: the figures depend on the machine and its load.
"""
import argparse
import statistics
import time

import numpy as np

import clrt


def obj_vertices(path):
    rows = [line.split()[1:4] for line in open(path) if line.startswith("v ")]
    return np.array(rows, dtype=np.float32)


def ms(call):
    start = time.perf_counter()
    call()
    return (time.perf_counter() - start) * 1e3


def row(label, scene, edit, reps, device):
    render = lambda: scene.render(320, 180, device=device)  # noqa: E731
    render()
    plain = statistics.median(ms(render) for _ in range(reps))
    edits, after = [], []
    for k in range(reps):
        edits.append(ms(lambda: (edit(k), scene.update())))
        after.append(ms(render))
    print(f"{label:<34} {statistics.median(edits):10.3f} {statistics.median(after):10.1f} {plain:10.1f}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("mesh", help="an .obj mesh (the vertex edit moves its vertices)")
    ap.add_argument("instanced", help="a scene of many instances (the transform edit moves one)")
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--device", default="host")
    a = ap.parse_args()
    print(f"{'edit':<34} {'edit+update':>10} {'next render':>10} {'no edit':>10}   (ms, medians of {a.reps})")
    mesh = clrt.Scene.load(a.mesh)
    # The camera is set to one view before the row, and again as the edit: the next render and
    # the render without an edit see the same view, so they compare like with like.
    view = ((0.1, 0.2, 3), (0, 0.1, 0), (0, 1, 0), 40)
    mesh.set_camera(*view)
    row("camera", mesh, lambda k: mesh.set_camera(*view), a.reps, a.device)
    row("light", mesh, lambda k: mesh.add_point_light((1 + k, 3, 2), (5, 5, 5)), a.reps, a.device)
    if hasattr(mesh, "set_material"):
        row("material", mesh, lambda k: mesh.set_material(0, (0.2, 0.1 * k, 0.7)), a.reps, a.device)
    v = obj_vertices(a.mesh)
    extent = float(np.max(v.max(axis=0) - v.min(axis=0)))
    row("vertices", mesh, lambda k: mesh.set_vertices(0, v + np.float32(1e-6 * extent * (k + 1))), a.reps, a.device)
    tet_v = v.min(axis=0) + np.float32(0.02 * extent) * np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]],
                                                                  dtype=np.float32)
    tet_f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]], dtype=np.uint32)
    row("added mesh (a tetrahedron) + instance", mesh, lambda k: mesh.add_instance(mesh.add_mesh(tet_v, tet_f)),
        a.reps, a.device)
    swarm = clrt.Scene.load(a.instanced)
    name = a.instanced.split("/")[-1]
    row("one transform of " + name, swarm,
        lambda k: swarm.set_transform(0, np.diag([1.0, 1.0, 1.0, 1.0]) + np.eye(4, k=3) * 0.01 * (k + 1)), a.reps,
        a.device)
    row("added instance in " + name, swarm,
        lambda k: swarm.add_instance(0, np.diag([1.0, 1.0, 1.0, 1.0]) + np.eye(4, k=3) * 0.5 * (k + 1)), a.reps,
        a.device)


if __name__ == "__main__":
    main()
