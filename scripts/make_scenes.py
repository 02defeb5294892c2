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
              {"name": "ground", "file": "../ground.obj"}]
    inst = [{"mesh": "ground", "scale": [14, 1, 14], "color": [0.75, 0.75, 0.72]},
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
    default()
    armadillos()
    swarm()
    mixed()
