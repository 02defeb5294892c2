#!/usr/bin/env python3
"""Writes the tiny scenes of the oclgrind check into a directory: a few hundred triangles each,
so that every kernel variant runs under the simulator in seconds.

usage: make_scenes.py OUT_DIR ASSET_DIR

  sphere.obj   UV sphere, 288 triangles, vertex normals and texture coordinates (checker.png)
  torus.obj    torus, 192 triangles, positions only
  box.obj      the committed textured box (copied with its MTL file and texture)
  full.json    TLAS variant with everything: a normal-mapped sphere, textured boxes (one mirrored
               by a negative scale, one a reflecting mirror), a torus, a point and a
               directional light, motion (for --frames)
  single.json  one identity instance of the sphere, reflecting, one light: the RT_SINGLE
               variant with normals, textures and mirror code
  dark.json    two instances of the torus and no light: no occlusion kernel, geometric normals
  empty.json   no instances at all (an empty TLAS), one light
  odd.rays     ray records that must be rejected or handled at the edges: NaN and infinite
               origins and directions, zero direction, tmin > tmax, tmin = tmax, huge tmax
Seeded; rerunning writes the same files."""
import json
import math
import os
import shutil
import struct
import sys


def sphere(path, segments=16, rings=10):
    with open(path, "w") as f:
        f.write("mtllib sphere.mtl\nusemtl checker\n")
        # (rings + 1) x (segments + 1) grid: the seam column is duplicated for its texture coordinate
        for r in range(rings + 1):
            phi = math.pi * r / rings
            for s in range(segments + 1):
                th = 2 * math.pi * s / segments
                n = (math.sin(phi) * math.cos(th), math.cos(phi), math.sin(phi) * math.sin(th))
                f.write("v %.6f %.6f %.6f\nvn %.6f %.6f %.6f\nvt %.6f %.6f\n" % (n + n + (s / segments, 1 - r / rings)))
        idx = lambda r, s: r * (segments + 1) + s + 1
        count = 0
        for r in range(rings):
            for s in range(segments):
                a, b, c, d = idx(r, s), idx(r, s + 1), idx(r + 1, s), idx(r + 1, s + 1)
                # the pole rows keep their zero-area triangles: the builder must drop them
                for t in ((a, b, d), (a, d, c)):
                    f.write("f %d/%d/%d %d/%d/%d %d/%d/%d\n" % tuple(i for v in t for i in (v, v, v)))
                    count += 1
    with open(os.path.join(os.path.dirname(path), "sphere.mtl"), "w") as f:
        f.write("newmtl checker\nKd 1 1 1\nmap_Kd checker.png\n")
    return count


def torus(path, nu=16, nv=6, major=1.0, minor=0.35):
    with open(path, "w") as f:
        for i in range(nu):
            for j in range(nv):
                u, v = 2 * math.pi * i / nu, 2 * math.pi * j / nv
                f.write("v %.6f %.6f %.6f\n" % ((major + minor * math.cos(v)) * math.cos(u), minor * math.sin(v),
                                               (major + minor * math.cos(v)) * math.sin(u)))
        for i in range(nu):
            for j in range(nv):
                a, b = i * nv + j + 1, ((i + 1) % nu) * nv + j + 1
                c, d = i * nv + (j + 1) % nv + 1, ((i + 1) % nu) * nv + (j + 1) % nv + 1
                f.write("f %d %d %d\nf %d %d %d\n" % (a, b, d, a, d, c))
    return 2 * nu * nv


def write_json(path, scene):
    with open(path, "w") as f:
        json.dump(scene, f, indent=1)
        f.write("\n")


def odd_rays(path):
    inf, nan = float("inf"), float("nan")
    rays = [
        (nan, 0, 5, 0, 0, 0, -1, inf), (0, inf, 5, 0, 0, 0, -1, inf), (0, 0, 5, 0, nan, 0, -1, inf),
        (0, 0, 5, 0, 0, -inf, -1, inf), (0, 0, 5, 0, 0, 0, 0, inf), (0, 0, 5, 3, 0, 0, -1, 1),
        (0, 0, 5, 4, 0, 0, -1, 4), (0, 0, 5, nan, 0, 0, -1, inf), (0, 0, 5, 0, 0, 0, -1, nan),
        (0, 0, 5, -inf, 0, 0, -1, inf), (0, 0, 5, 0, 0, 0, -1, 3.0e38), (0, 0, 5, 0, -0.0, -0.0, -1, inf),
        (0, 0, 0, 0, 0, 1, 0, inf), (0.5, 0.5, 0.5, 0, 1, 1, 1, inf), (1e30, 0, 0, 0, -1, 0, 0, inf),
        (0, 0, 5, 0, 1e-30, 1e-30, -1, inf),
    ]
    with open(path, "wb") as f:
        for r in rays:
            f.write(struct.pack("<8f", *r))


def main():
    out, assets = sys.argv[1], sys.argv[2]
    os.makedirs(out, exist_ok=True)
    for name in ("checker.png", "textured_box.mtl"):
        shutil.copyfile(os.path.join(assets, name), os.path.join(out, name))
    shutil.copyfile(os.path.join(assets, "textured_box.obj"), os.path.join(out, "box.obj"))
    tris = sphere(os.path.join(out, "sphere.obj")) + torus(os.path.join(out, "torus.obj")) + 12
    camera = {"eye": [0, 1.5, 6], "target": [0, 0.3, 0], "up": [0, 1, 0], "fov_y": 50}
    write_json(os.path.join(out, "full.json"), {
        "meshes": [{"name": "sphere", "file": "sphere.obj"}, {"name": "box", "file": "box.obj"},
                   {"name": "torus", "file": "torus.obj"}],
        "instances": [
            {"mesh": "sphere", "translate": [-1.3, 0.5, 0], "scale": 0.8, "color": [0.9, 0.8, 0.7],
             "motion": {"spin": [0, 1, 0, 90], "bounce": [0, 0.5, 0], "period": 1.0}},
            {"mesh": "box", "translate": [1.3, 0.5, 0], "rotate": [0, 1, 0, 30], "scale": [-0.6, 0.6, 0.6]},
            {"mesh": "box", "translate": [0, 0.5, -2.5], "scale": [2.5, 1.5, 0.1], "mirror": 0.8},
            {"mesh": "torus", "translate": [0, -0.4, 0.5], "rotate": [1, 0, 0, 20], "scale": [2, 1, 1.5]}],
        "camera": camera,
        "lights": [{"type": "point", "position": [3, 5, 4], "intensity": [30, 30, 30]},
                   {"type": "directional", "direction": [-0.3, -1, -0.2], "intensity": [0.4, 0.4, 0.4]}],
        "fps": 4})
    write_json(os.path.join(out, "single.json"), {
        "meshes": [{"name": "sphere", "file": "sphere.obj"}],
        "instances": [{"mesh": "sphere", "mirror": 0.5}],
        "camera": {"eye": [0.3, 0.5, 3], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 60},
        "lights": [{"type": "point", "position": [2, 3, 2], "intensity": [10, 10, 10]}]})
    write_json(os.path.join(out, "dark.json"), {
        "meshes": [{"name": "torus", "file": "torus.obj"}],
        "instances": [{"mesh": "torus"}, {"mesh": "torus", "translate": [0.5, 0.2, 0], "rotate": [1, 0, 0, 90]}],
        "camera": {"eye": [0, 2, 4], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 50}})
    write_json(os.path.join(out, "empty.json"), {
        "meshes": [], "instances": [], "camera": camera,
        "lights": [{"type": "point", "position": [3, 5, 4], "intensity": [30, 30, 30]}]})
    odd_rays(os.path.join(out, "odd.rays"))
    print("make_scenes: %d triangles in %s" % (tris, out))


if __name__ == "__main__":
    main()
