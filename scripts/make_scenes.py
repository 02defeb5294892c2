#!/usr/bin/env python3
"""Writes the committed scene files under assets/scenes/ and the ground plane assets/ground.obj.
Seeded, so rerunning reproduces the same files."""
import json
import math
import os
import random

HERE = os.path.dirname(os.path.abspath(__file__))
ASSETS = os.path.join(HERE, "..", "assets")
SCENES = os.path.join(ASSETS, "scenes")

# Bottoms of the fetched meshes (min y, object space), measured on the cached OBJs.
DRAGON_MIN_Y = 0.0527743
ARMADILLO_MIN_Y = -54.2018
BUNNY_MIN_Y = -0.991233


def write(name, scene):
    with open(os.path.join(SCENES, name), "w") as f:
        json.dump(scene, f, indent=1)
        f.write("\n")


def ground():
    # A 2x2 quad at y = 0 facing up, scaled per scene.
    with open(os.path.join(ASSETS, "ground.obj"), "w") as f:
        f.write("# unit ground quad, y = 0\nv -1 0 -1\nv 1 0 -1\nv 1 0 1\nv -1 0 1\n"
                "vn 0 1 0\nf 1//1 3//1 2//1\nf 1//1 4//1 3//1\n")


def png(path, w, h, pixel):
    """Writes an 8-bit RGB PNG (no dependencies: zlib + CRCs)."""
    import struct
    import zlib
    raw = b"".join(b"\x00" + bytes(c for x in range(w) for c in pixel(x, y)) for y in range(h))
    def chunk(tag, data):
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)) +
                chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


def textured_box():
    # A unit cube with per-face texture coordinates and a checker texture with a gradient,
    # so orientation and filtering are visible.
    def pixel(x, y):
        c = ((x // 8) + (y // 8)) % 2
        return (230, 200 - 2 * y, 60) if c else (40 + 2 * x, 70, 160)
    png(os.path.join(ASSETS, "checker.png"), 64, 64, pixel)
    with open(os.path.join(ASSETS, "textured_box.mtl"), "w") as f:
        f.write("newmtl checker\nKd 1 1 1\nmap_Kd checker.png\n")
    v = [(-1, -1, -1), (1, -1, -1), (1, 1, -1), (-1, 1, -1), (-1, -1, 1), (1, -1, 1), (1, 1, 1), (-1, 1, 1)]
    faces = [(4, 5, 6, 7), (1, 0, 3, 2), (5, 1, 2, 6), (0, 4, 7, 3), (7, 6, 2, 3), (0, 1, 5, 4)]
    with open(os.path.join(ASSETS, "textured_box.obj"), "w") as f:
        f.write("# unit cube with texture coordinates\nmtllib textured_box.mtl\nusemtl checker\n")
        for p in v:
            f.write("v %d %d %d\n" % p)
        f.write("vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n")
        for a, b, c, d in faces:
            f.write("f %d/1 %d/2 %d/3 %d/4\n" % (a + 1, b + 1, c + 1, d + 1))


def rand_axis(rng):
    while True:
        v = [rng.gauss(0, 1) for _ in range(3)]
        n = math.sqrt(sum(x * x for x in v))
        if n > 1e-3:
            return [round(x / n, 6) for x in v]


def default():
    meshes = [{"name": "dragon", "file": "../cache/dragon_48k.obj"},
              {"name": "bunny", "file": "../cache/bunny.obj"},
              {"name": "armadillo", "file": "../cache/armadillo.obj"},
              {"name": "ground", "file": "../ground.obj"},
              {"name": "box", "file": "../textured_box.obj"}]
    inst = [{"mesh": "ground", "scale": [14, 1, 14], "color": [0.75, 0.75, 0.72]},
            {"mesh": "box", "translate": [0, 0.8, 3.6], "rotate": [0, 1, 0, 35], "scale": 0.8, "color": [1, 1, 1]},
            {"mesh": "ground", "translate": [0, 3, -6], "rotate": [1, 0, 0, 90], "scale": [6, 1, 3],
             "mirror": 0.85, "color": [0.9, 0.9, 0.95]}]
    colors = [[0.8, 0.25, 0.2], [0.25, 0.6, 0.3], [0.25, 0.4, 0.8], [0.85, 0.7, 0.25]]
    k = 0
    for i in range(-2, 3):
        for j in range(-1, 2):
            s = 12.0
            inst.append({"mesh": "dragon", "translate": [i * 2.4, -DRAGON_MIN_Y * s, j * 2.4 - 1],
                         "rotate": [0, 1, 0, 25 * k], "scale": s, "color": colors[k % 4]})
            k += 1
    inst.append({"mesh": "bunny", "translate": [-4.5, -BUNNY_MIN_Y * 0.8, 3], "scale": 0.8,
                 "color": [0.9, 0.9, 0.85]})
    inst.append({"mesh": "armadillo", "translate": [4.5, -ARMADILLO_MIN_Y * 0.015, 3], "rotate": [0, 1, 0, 200],
                 "scale": 0.015, "color": [0.7, 0.55, 0.4]})
    write("default.json", {"meshes": meshes, "instances": inst,
                           "camera": {"eye": [0, 5, 12], "target": [0, 1, -1], "up": [0, 1, 0], "fov_y": 50},
                           "lights": [{"type": "point", "position": [6, 12, 8], "intensity": [250, 240, 220]},
                                      {"type": "directional", "direction": [-0.3, -1, -0.2],
                                       "intensity": [0.35, 0.35, 0.4]}]})


def armadillos():
    rng = random.Random(6)
    s = 0.012
    inst = [{"mesh": "ground", "scale": [20, 1, 20], "color": [0.7, 0.7, 0.7]}]
    for i in range(16):
        for j in range(16):
            inst.append({"mesh": "armadillo",
                         "translate": [-15 + 2 * i, -ARMADILLO_MIN_Y * s, -15 + 2 * j],
                         "rotate": rand_axis(rng) + [round(rng.uniform(0, 360), 3)], "scale": s,
                         "motion": {"bounce": [0, round(rng.uniform(1, 3), 3), 0],
                                    "period": round(rng.uniform(0.6, 1.4), 3),
                                    "phase": round(rng.uniform(0, 1), 3)}})
    write("armadillos.json", {"meshes": [{"name": "armadillo", "file": "../cache/armadillo.obj"},
                                         {"name": "ground", "file": "../ground.obj"}],
                              "instances": inst,
                              "camera": {"eye": [0, 14, 26], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 50},
                              "lights": [{"type": "point", "position": [10, 30, 20], "intensity": [1500, 1500, 1500]}]})


def swarm():
    rng = random.Random(10)
    inst = []
    for _ in range(10000):
        inst.append({"mesh": "dragon",
                     "translate": [round(rng.uniform(-20, 20), 4), round(rng.uniform(-5, 5), 4),
                                   round(rng.uniform(-20, 20), 4)],
                     "rotate": rand_axis(rng) + [round(rng.uniform(0, 360), 3)],
                     "scale": round(rng.uniform(2, 6), 4)})
    write("swarm.json", {"meshes": [{"name": "dragon", "file": "../cache/dragon_48k.obj"}], "instances": inst,
                         "camera": {"eye": [0, 8, 45], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 55},
                         "lights": [{"type": "directional", "direction": [-0.4, -1, -0.3], "intensity": [1, 1, 1]}]})


def mixed():
    inst = [
        {"mesh": "bunny", "translate": [-3, 1, 0], "scale": [1, 1.6, 0.5], "color": [0.8, 0.8, 0.7]},
        {"mesh": "armadillo", "translate": [0, 1, 0], "rotate": [0, 1, 0, 30], "scale": [0.02, 0.012, 0.016]},
        {"mesh": "dragon", "translate": [3, 0, 0], "scale": [15, 15, 30], "color": [0.3, 0.7, 0.3]},
        # mirrored (negative determinant) and sheared copy of the dragon
        {"mesh": "dragon", "matrix": [-15, 3, 0, 3, 0, 15, 0, 0, 0, 0, 15, -3, 0, 0, 0, 1], "color": [0.7, 0.3, 0.3]},
        # a tiny bunny 1e5 units from the origin
        {"mesh": "bunny", "translate": [100000, 0.5, 0], "scale": 0.001},
    ]
    write("mixed.json", {"meshes": [{"name": "bunny", "file": "../cache/bunny.obj"},
                                    {"name": "armadillo", "file": "../cache/armadillo.obj"},
                                    {"name": "dragon", "file": "../cache/dragon_48k.obj"}],
                         "instances": inst,
                         "camera": {"eye": [0, 3, 10], "target": [0, 1, 0], "up": [0, 1, 0], "fov_y": 50},
                         "lights": [{"type": "point", "position": [5, 10, 8], "intensity": [200, 200, 200]}]})


if __name__ == "__main__":
    os.makedirs(SCENES, exist_ok=True)
    ground()
    textured_box()
    default()
    armadillos()
    swarm()
    mixed()
