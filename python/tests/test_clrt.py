"""Tests of the Python module clrt against the clrt command line on the same rays and scenes.

ctest runs them (tests/CMakeLists.txt) with PYTHONPATH at the built module, CLRT_BINARY naming
the command line and CLRT_ASSET_DIR the assets; by hand:
    PYTHONPATH=build/python CLRT_BINARY=build/clrt /usr/bin/python3 -m pytest -q python/tests
A missing mesh (assets/fetch.sh not run) fails the tests that need it, naming the mesh. Where no
OpenCL device exists the device="cl" cases are skipped, or fail when CLRT_REQUIRE_OPENCL=1.
"""
import json
import os
import re
import subprocess
import threading

import numpy as np
import pytest

# Mesa's rusticl lists its CPU device only when asked (as the C++ suites ask, tests/test_main.cc).
os.environ.setdefault("RUSTICL_ENABLE", "llvmpipe")

import clrt  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE = os.path.dirname(os.path.dirname(HERE))
ASSETS = os.environ.get("CLRT_ASSET_DIR", os.path.join(SOURCE, "assets"))
BINARY = os.environ.get("CLRT_BINARY", os.path.join(SOURCE, "build", "clrt"))
WIDTH, HEIGHT = 64, 48
HIT_RECORD = np.dtype([("t", "<f4"), ("u", "<f4"), ("v", "<f4"), ("instance", "<u4"), ("primitive", "<u4")])


def asset(rel):
    path = os.path.join(ASSETS, rel)
    if not os.path.isfile(path):
        pytest.fail(f"{path} is missing (run assets/fetch.sh)")
    return path


def scene_path(name):
    """A scene argument: a mesh under cache/ or a committed scene file (whose meshes must be there)."""
    if name.endswith(".obj"):
        return asset(os.path.join("cache", name))
    path = asset(os.path.join("scenes", name))
    for mesh in json.load(open(path))["meshes"]:
        asset(os.path.normpath(os.path.join("scenes", mesh["file"])))
    return path


def run_clrt(*args):
    if not os.access(BINARY, os.X_OK):
        pytest.fail(f"{BINARY} is not an executable (set CLRT_BINARY)")
    done = subprocess.run([BINARY, *map(str, args)], capture_output=True, text=True)
    assert done.returncode == 0, f"clrt {' '.join(map(str, args))} failed: {done.stderr.strip()}"
    return done.stdout


def cl_available():
    """Whether device="cl" can be tested: an OpenCL device, or a failure when CI requires one."""
    if clrt.devices():
        return True
    if os.environ.get("CLRT_REQUIRE_OPENCL") == "1":
        pytest.fail("no OpenCL device, but CLRT_REQUIRE_OPENCL=1")
    return False


def devices_to_test():
    return ["host", "cl"] if cl_available() else ["host"]


def read_rays(path):
    return np.fromfile(path, dtype="<f4").reshape(-1, 8)


def split(rays):
    return rays[:, 0:3], rays[:, 4:7], rays[:, 3], rays[:, 7]


def assert_hits_equal(hits, expected, what):
    """hits (clrt.Hits) equal the hit records `expected` bit for bit, naming the first ray that differs."""
    for field in HIT_RECORD.names:
        got = getattr(hits, field)
        want = expected[field]
        assert got.shape == want.shape, f"{what}: {field} has shape {got.shape}, expected {want.shape}"
        same = got.view(np.uint32) == want.view(np.uint32)
        if not same.all():
            i = int(np.flatnonzero(~same)[0])
            pytest.fail(f"{what}: {field} differs at ray {i} of {len(same)}: {got[i]!r} against {want[i]!r} "
                        f"({int((~same).sum())} rays differ)")


def hits_as_records(hits):
    out = np.empty(len(hits.t), HIT_RECORD)
    for field in HIT_RECORD.names:
        out[field] = getattr(hits, field)
    return out


def read_obj(path):
    """The v and f lines of an OBJ as clrt loads it (faces of more than three corners as a fan)."""
    vertices, faces = [], []
    with open(path) as f:
        for line in f:
            parts = line.split()
            if not parts:
                continue
            if parts[0] == "v":
                vertices.append([float(x) for x in parts[1:4]])
            elif parts[0] == "f":
                corners = [int(c.split("/")[0]) - 1 for c in parts[1:]]
                faces += [[corners[0], corners[k], corners[k + 1]] for k in range(1, len(corners) - 1)]
    return np.array(vertices, dtype=np.float64).astype(np.float32), np.array(faces, dtype=np.int64)


@pytest.fixture(scope="module")
def bunny_arrays():
    return read_obj(asset("cache/bunny.obj"))


@pytest.fixture(scope="module")
def bunny():
    return clrt.Scene.load(asset("cache/bunny.obj"))


def rotation_y(degrees, translate, scale):
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    m = np.array([[c, 0, s, 0], [0, 1, 0, 0], [-s, 0, c, 0], [0, 0, 0, 1]]) @ np.diag([scale, scale, scale, 1.0])
    m[:3, 3] = translate
    return m


# (1) The module's hits are the command line's on the same rays and scene.


@pytest.mark.parametrize("name", ["bunny.obj", "mixed.json", "armadillos.json"])
def test_hits_equal_command_line(name, tmp_path):
    path = scene_path(name)
    rays_bin, hits_bin = tmp_path / "rays.bin", tmp_path / "hits.bin"
    run_clrt("rays", path, "--kind", "camera", "-o", rays_bin, "--width", WIDTH, "--height", HEIGHT)
    run_clrt("trace", path, "--rays", rays_bin, "--hits", hits_bin, "--device", "host")
    rays = read_rays(rays_bin)
    expected = np.fromfile(hits_bin, dtype=HIT_RECORD)
    assert len(expected) == WIDTH * HEIGHT and np.isfinite(expected["t"]).any() and np.isinf(expected["t"]).any()
    scene = clrt.Scene.load(path)
    np.testing.assert_array_equal(scene.camera_rays(WIDTH, HEIGHT).view(np.uint32), rays.view(np.uint32),
                                  err_msg=f"{name}: camera_rays differ from clrt rays --kind camera")
    for device in devices_to_test():
        assert_hits_equal(scene.intersect(*split(rays), device=device), expected, f"{name} on {device}")
        assert_hits_equal(scene.intersect_rays(rays, device=device), expected, f"{name} records on {device}")


@pytest.mark.parametrize("name", ["bunny.obj", "mixed.json", "armadillos.json"])
def test_occlusion_equal_command_line(name, tmp_path):
    path = scene_path(name)
    rays_bin, flags_bin = tmp_path / "rays.bin", tmp_path / "occluded.bin"
    run_clrt("rays", path, "--kind", "shadow", "-o", rays_bin, "--width", WIDTH, "--height", HEIGHT)
    run_clrt("trace", path, "--rays", rays_bin, "--hits", flags_bin, "--occlusion", "--device", "host")
    rays = read_rays(rays_bin)
    expected = np.fromfile(flags_bin, dtype=np.uint8).astype(bool)
    assert len(expected) == len(rays) > 0 and expected.any() and not expected.all()
    scene = clrt.Scene.load(path)
    for device in devices_to_test():
        for got in (scene.occluded(*split(rays), device=device), scene.occluded_rays(rays, device=device)):
            assert got.dtype == np.bool_ and got.shape == expected.shape
            differ = np.flatnonzero(got != expected)
            assert differ.size == 0, f"{name} on {device}: occlusion differs at ray {differ[0]} ({differ.size} rays)"


def test_occluded_agrees_with_closest(bunny):
    rays = bunny.camera_rays(WIDTH, HEIGHT)
    hits = bunny.intersect_rays(rays, device="host")
    np.testing.assert_array_equal(bunny.occluded_rays(rays, device="host"), np.isfinite(hits.t))


def test_miss_encoding(bunny):
    hits = bunny.intersect([[0, 0, 10], [0, 0, 10]], [[0, 0, -1], [0, 0, 1]], device="host")
    assert hits.t.dtype == np.float32 and hits.u.dtype == np.float32 and hits.v.dtype == np.float32
    assert hits.instance.dtype == np.uint32 and hits.primitive.dtype == np.uint32
    assert np.isfinite(hits.t[0]) and hits.instance[0] == 0 and hits.primitive[0] < 69666
    assert hits.t[1] == np.inf and hits.u[1] == 0 and hits.v[1] == 0
    assert hits.instance[1] == clrt.INVALID_ID == 4294967295 and hits.primitive[1] == clrt.INVALID_ID
    assert set(hits._asdict()) == {"t", "u", "v", "instance", "primitive"}
    assert all(a.flags.c_contiguous and a.shape == (2,) for a in hits)
    before = hits_as_records(hits)
    bunny.intersect([[0, 0, 10]] * 2, [[0, 0, 1]] * 2, device="host")  # the module's scratch arrays again
    assert_hits_equal(hits, before, "hits after another call")


def test_tmin_tmax_scalars_and_arrays(bunny):
    rays = bunny.camera_rays(WIDTH, HEIGHT)
    origins, directions, _, _ = split(rays)
    full = bunny.intersect(origins, directions, device="host")
    hit_t = full.t[np.isfinite(full.t)]
    cut = float(np.median(hit_t))
    near = bunny.intersect(origins, directions, tmax=cut, device="host")
    inside = full.t <= cut
    np.testing.assert_array_equal(np.isfinite(near.t), inside)
    np.testing.assert_array_equal(near.t[inside], full.t[inside])
    per_ray = bunny.intersect(origins, directions, tmin=np.zeros(len(rays)), tmax=np.full(len(rays), cut),
                              device="host")
    assert_hits_equal(per_ray, hits_as_records(near), "per-ray tmin/tmax against scalars")


def test_nan_rays_miss(bunny):
    origins = np.array([[0, 0, 10], [np.nan, 0, 10], [0, 0, 10]], np.float32)
    directions = np.array([[0, 0, -1], [0, 0, -1], [np.nan, np.nan, np.nan]], np.float32)
    hits = bunny.intersect(origins, directions, device="host")
    assert np.isfinite(hits.t[0]) and np.isinf(hits.t[1:]).all()
    assert (hits.instance[1:] == clrt.INVALID_ID).all()
    assert not bunny.occluded(origins, directions, device="host")[1:].any()


def test_empty_batch(bunny):
    hits = bunny.intersect(np.zeros((0, 3)), np.zeros((0, 3)), device="host")
    assert all(len(a) == 0 for a in hits)
    assert bunny.occluded(np.zeros((0, 3)), np.zeros((0, 3)), device="host").shape == (0,)


# (2) A mesh given as arrays answers like the same mesh loaded from the OBJ.


def test_from_arrays_equals_obj(bunny, bunny_arrays):
    vertices, faces = bunny_arrays
    assert faces.shape == (69666, 3)
    scene = clrt.Scene.from_arrays(vertices, faces)
    assert scene.mesh_count == 1 and scene.instance_count == 1
    rays = bunny.camera_rays(WIDTH, HEIGHT)
    np.testing.assert_array_equal(scene.camera_rays(WIDTH, HEIGHT), rays, err_msg="the framing cameras differ")
    expected = hits_as_records(bunny.intersect_rays(rays, device="host"))
    for device in devices_to_test():
        assert_hits_equal(scene.intersect(*split(rays), device=device), expected, f"from_arrays on {device}")
    for dtype in (np.int32, np.uint32):
        assert_hits_equal(clrt.Scene.from_arrays(vertices, faces.astype(dtype)).intersect_rays(rays, device="host"),
                          expected, f"faces as {np.dtype(dtype).name}")
    # the same framing camera and default light as a bare .obj: the same image
    np.testing.assert_array_equal(scene.render(WIDTH, HEIGHT, device="host"), bunny.render(WIDTH, HEIGHT, device="host"))


def test_two_instances_equal_scene_file(bunny_arrays, tmp_path):
    vertices, faces = bunny_arrays
    transforms = np.stack([rotation_y(30, [-1.5, 0.25, 0], 2.0), rotation_y(-75, [1.25, 0, -0.5], 0.75)])
    doc = {"meshes": [{"name": "bunny", "file": asset("cache/bunny.obj")}],
           "instances": [{"mesh": "bunny", "matrix": [float(x) for x in m.ravel()]} for m in transforms],
           "camera": {"eye": [0, 1, 6], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 45}}
    path = tmp_path / "two_bunnies.json"
    path.write_text(json.dumps(doc))
    from_file = clrt.Scene.load(path)
    rays = from_file.camera_rays(WIDTH, HEIGHT)
    expected = hits_as_records(from_file.intersect_rays(rays, device="host"))
    assert set(np.unique(expected["instance"])) == {0, 1, clrt.INVALID_ID}
    scene = clrt.Scene.from_arrays(vertices, faces, transforms=transforms)
    assert scene.instance_count == 2
    for device in devices_to_test():
        assert_hits_equal(scene.intersect_rays(rays, device=device), expected, f"two instances on {device}")
    # the same scene built step by step
    built = clrt.Scene()
    mesh = built.add_mesh(vertices, faces)
    assert [built.add_instance(mesh, m) for m in transforms] == [0, 1]
    built.set_camera([0, 1, 6], [0, 0, 0], [0, 1, 0], 45)
    assert built.pending
    built.update()
    assert not built.pending
    assert_hits_equal(built.intersect_rays(rays, device="host"), expected, "add_mesh + add_instance")
    np.testing.assert_array_equal(built.camera_rays(WIDTH, HEIGHT), rays)


def test_set_transform_and_vertices(bunny_arrays, tmp_path):
    vertices, faces = bunny_arrays
    a, b = rotation_y(0, [0, 0, 0], 1.0), rotation_y(40, [0.5, 0, 0], 1.5)
    scene = clrt.Scene.from_arrays(vertices, faces, transforms=np.stack([a, a]))
    moved = clrt.Scene.from_arrays(vertices, faces, transforms=np.stack([a, b]))
    rays = moved.camera_rays(WIDTH, HEIGHT)
    scene.set_transform(1, b)
    with pytest.raises(clrt.Error, match="update"):
        scene.intersect_rays(rays, device="host")
    scene.update()
    # a refit TLAS walks the instances in another order: the same closest hits where t differs
    got, want = scene.intersect_rays(rays, device="host"), moved.intersect_rays(rays, device="host")
    np.testing.assert_array_equal(got.t, want.t)
    scene.set_vertices(0, vertices + np.float32(100))
    scene.update()
    assert np.isinf(scene.intersect_rays(rays, device="host").t).all()
    scene.set_vertices(0, vertices)
    scene.update()
    np.testing.assert_array_equal(scene.intersect_rays(rays, device="host").t, want.t)


def test_info_and_counts(bunny):
    info = bunny.info()
    assert info["path"].endswith("bunny.obj") and info["instances"] == 1 and info["lights"] == 1
    assert info["meshes"][0]["triangles"] == 69666 and info["meshes"][0]["quality"] == "medium"
    assert info["memory_bytes"]["wide"] > 0
    assert bunny.mesh_count == 1 and bunny.instance_count == 1 and not bunny.pending
    assert clrt.Scene.load(asset("cache/bunny.obj"), quality="fast").info()["meshes"][0]["quality"] == "fast"


def test_lights_sky_time(bunny_arrays):
    vertices, faces = bunny_arrays
    scene = clrt.Scene()
    scene.add_instance(scene.add_mesh(vertices, faces), color=(0.2, 0.5, 0.9), mirror=0.25)
    scene.add_point_light([2, 4, 3], [30, 30, 30])
    scene.add_directional_light([0, -1, 0], [0.5, 0.5, 0.5])
    scene.set_sky([0, 0, 1], [1, 1, 1])
    scene.set_time(0.5)
    scene.update()
    assert scene.info()["lights"] == 2 and scene.time == 0.5
    image = scene.render(32, 24, device="host")
    assert image.shape == (24, 32, 3) and image.dtype == np.float32 and np.isfinite(image).all()



def test_shading_edits_apply_at_once(bunny_arrays):
    """set_material, set_camera, set_sky and a light on a built scene: no update() needed, and the
    render equals a scene built with those values from the start, bit for bit."""
    vertices, faces = bunny_arrays

    def built(color, eye, sky, lights):
        s = clrt.Scene()
        s.add_instance(s.add_mesh(vertices, faces), color=color)
        s.set_camera(eye, [0, 0.1, 0], [0, 1, 0], 40)
        s.set_sky(*sky)
        for p in lights:
            s.add_point_light(p, [30, 30, 30])
        s.update()
        return s

    live = built((0.8, 0.8, 0.8), [0, 0.2, 0.5], ([0.5, 0.7, 0.9], [0.9, 0.9, 0.9]), [[2, 4, 3]])
    live.render(32, 24, device="host")
    live.set_material(0, (0.2, 0.7, 0.3), mirror=0.0)
    live.set_camera([0.3, 0.25, 0.45], [0, 0.1, 0], [0, 1, 0], 40)
    live.set_sky([0.1, 0.1, 0.3], [0.4, 0.2, 0.1])
    live.add_point_light([-2, 3, 1], [30, 30, 30])
    assert not live.pending
    fresh = built((0.2, 0.7, 0.3), [0.3, 0.25, 0.45], ([0.1, 0.1, 0.3], [0.4, 0.2, 0.1]), [[2, 4, 3], [-2, 3, 1]])
    np.testing.assert_array_equal(live.render(32, 24, device="host"), fresh.render(32, 24, device="host"),
                                  err_msg="shading edits on a built scene differ from a scene built with them")
    with pytest.raises(ValueError, match="instances\\[5\\]: does not exist"):
        live.set_material(5, (1, 1, 1))
    with pytest.raises(ValueError, match="mirror"):
        live.set_material(0, (1, 1, 1), mirror=2.0)


# (3) Bad arguments raise ValueError naming the argument; the library's failures clrt.Error.


def test_bad_ray_arrays(bunny):
    good = np.zeros((5, 3), np.float32)
    cases = [
        ((np.zeros((5, 2)), good), r"origins: expected shape \(N, 3\), got \(5, 2\)"),
        ((good, np.zeros((4, 3))), r"directions: 4 rows for 5 origins"),
        ((np.zeros(3), good), r"origins: expected shape \(N, 3\), got \(3,\)"),
        ((good, np.zeros((5, 3, 1))), r"directions: expected shape \(N, 3\), got \(5, 3, 1\)"),
        ((np.full((5, 3), "a"), good), r"origins: expected real numbers, got dtype <U1"),
        (("abc", good), r"origins: expected real numbers"),
        ((good, np.zeros((5, 3), bool)), r"directions: expected real numbers, got dtype bool"),
        ((good, np.zeros((5, 3), complex)), r"directions: expected real numbers, got dtype complex128"),
        ((good, [[0, 0, None]] * 5), r"directions: expected real numbers, got dtype object"),
    ]
    for args, message in cases:
        with pytest.raises(ValueError, match=message):
            bunny.intersect(*args, device="host")
        with pytest.raises(ValueError, match=message):
            bunny.occluded(*args, device="host")
    with pytest.raises(ValueError, match=r"tmin: expected a number or shape \(N,\) with N = 5, got \(4,\)"):
        bunny.intersect(good, good, tmin=np.zeros(4), device="host")
    with pytest.raises(ValueError, match=r"tmax: expected a number or shape \(N,\) with N = 5, got \(5, 1\)"):
        bunny.intersect(good, good, tmax=np.zeros((5, 1)), device="host")
    with pytest.raises(ValueError, match=r"rays: expected shape \(N, 8\), got \(5, 3\)"):
        bunny.intersect_rays(good, device="host")


def test_bad_devices(bunny):
    good = np.zeros((1, 3), np.float32)
    with pytest.raises(ValueError, match="device: 'gpu' is not host, host:double, auto, cl or cl:P:D"):
        bunny.intersect(good, good, device="gpu")
    with pytest.raises(ValueError, match="device: expected a spec"):
        bunny.intersect(good, good, device=3)
    with pytest.raises(ValueError, match="layout: 'tiny' is not"):
        clrt.Device("host", layout="tiny")
    with pytest.raises(ValueError, match="packets: 'always' is not auto, on or off"):
        clrt.Device("host", packets="always")
    with pytest.raises(clrt.Error):
        clrt.Device("cl:97:0")


def test_bad_mesh_arrays(bunny_arrays):
    vertices, faces = bunny_arrays
    nan_vertices = vertices.copy()
    nan_vertices[7, 1] = np.nan
    inf_vertices = vertices.copy()
    inf_vertices[3, 0] = np.inf
    out_of_range = faces.copy()
    out_of_range[5, 2] = len(vertices)
    negative = faces.copy()
    negative[9, 0] = -1
    cases = [
        (dict(vertices=vertices[:, :2], faces=faces), r"vertices: expected shape \(V, 3\), got \(34835, 2\)"),
        (dict(vertices=nan_vertices, faces=faces), r"vertices: row 7 is not finite"),
        (dict(vertices=inf_vertices, faces=faces), r"vertices: row 3 is not finite"),
        (dict(vertices=vertices, faces=out_of_range), r"faces: index 34835 in row 5 is out of range for 34835 vertices"),
        (dict(vertices=vertices, faces=negative), r"faces: index -1 in row 9 is negative"),
        (dict(vertices=vertices, faces=negative.astype(np.int32)), r"faces: index -1 in row 9 is negative"),
        (dict(vertices=vertices, faces=out_of_range.astype(np.uint32)), r"faces: index 34835 in row 5 is out of range"),
        (dict(vertices=vertices, faces=faces.astype(np.float64)), r"faces: expected integer indices, got dtype float64"),
        (dict(vertices=vertices, faces=faces[:, :2]), r"faces: expected shape \(F, 3\), got \(69666, 2\)"),
        (dict(vertices=vertices, faces=faces.ravel()), r"faces: expected shape \(F, 3\), got \(208998,\)"),
        (dict(vertices=vertices, faces="0 1 2"), r"faces: expected integer indices, got dtype <U5"),
        (dict(vertices="vertices", faces=faces), r"vertices: expected real numbers, got dtype <U8"),
        (dict(vertices=vertices, faces=faces, normals=vertices[:10]),
         r"normals: expected shape \(V, 3\) with V = 34835, got \(10, 3\)"),
        (dict(vertices=vertices, faces=faces, uvs=vertices), r"uvs: expected shape \(V, 2\) with V = 34835, got \(34835, 3\)"),
        (dict(vertices=vertices, faces=faces[:0]), r"no triangles"),
        (dict(vertices=vertices, faces=faces, quality="best"), r"quality: 'best' is not fast, medium or high"),
    ]
    for kwargs, message in cases:
        with pytest.raises(ValueError, match=message):
            clrt.Scene.from_arrays(**kwargs)
        scene = clrt.Scene()
        with pytest.raises(ValueError, match=message):
            scene.add_mesh(**kwargs)
        assert scene.mesh_count == 0


def test_bad_transforms(bunny_arrays):
    vertices, faces = bunny_arrays
    singular = np.eye(4)
    singular[1, 1] = 0
    bad_row = np.eye(4)
    bad_row[3, 0] = 1
    not_finite = np.eye(4)
    not_finite[0, 3] = np.nan
    cases = [
        (not_finite, r"transform: not finite"),
        (np.eye(3), r"transform: expected shape \(4, 4\), got \(3, 3\)"),
        (np.eye(4).ravel(), r"transform: expected shape \(4, 4\), got \(16,\)"),
        (np.full((4, 4), "x"), r"transform: expected real numbers"),
        (singular, r"singular"),
        (bad_row, r"last row"),
    ]
    scene = clrt.Scene()
    mesh = scene.add_mesh(vertices, faces)
    for matrix, message in cases:
        with pytest.raises(ValueError, match=message):
            scene.add_instance(mesh, matrix)
    assert scene.instance_count == 0
    built = clrt.Scene.from_arrays(vertices, faces)
    for matrix, message in cases:
        with pytest.raises(ValueError, match=message):
            built.set_transform(0, matrix)
    with pytest.raises(ValueError, match=r"transforms\[1\]: not finite"):
        clrt.Scene.from_arrays(vertices, faces, transforms=np.stack([np.eye(4), not_finite]))
    with pytest.raises(ValueError, match=r"transforms: expected shape \(4, 4\) or \(K, 4, 4\), got \(2, 3, 4\)"):
        clrt.Scene.from_arrays(vertices, faces, transforms=np.zeros((2, 3, 4)))
    with pytest.raises(ValueError, match="singular"):
        clrt.Scene.from_arrays(vertices, faces, transforms=np.stack([np.eye(4), singular]))
    with pytest.raises(ValueError, match="mesh: -1 is not a valid index"):
        scene.add_instance(-1)
    with pytest.raises(ValueError, match="mesh 5 does not exist"):
        scene.add_instance(5)
    with pytest.raises(ValueError, match="color"):
        scene.add_instance(mesh, color=(1, 1))
    with pytest.raises(ValueError, match="instance"):
        built.set_transform(3, np.eye(4))
    with pytest.raises(ValueError, match="vertices given"):
        built.set_vertices(0, vertices[:100])
    with pytest.raises(ValueError, match=r"vertices: row 7 is not finite"):
        nan_vertices = vertices.copy()
        nan_vertices[7] = np.nan
        built.set_vertices(0, nan_vertices)
    with pytest.raises(ValueError, match="camera"):
        built.set_camera([0, 0, 0], [0, 0, 0], [0, 1, 0], 45)
    with pytest.raises(ValueError, match="not finite"):
        built.set_time(float("inf"))


def test_bad_files(tmp_path):
    missing = tmp_path / "missing.obj"
    with pytest.raises(clrt.Error) as raised:
        clrt.Scene.load(missing)
    message = str(raised.value)
    assert str(missing) in message and "\n" not in message
    assert isinstance(raised.value, RuntimeError) and not isinstance(raised.value, ValueError)
    broken = tmp_path / "broken.json"
    broken.write_text('{"meshes": [}')
    with pytest.raises(clrt.Error, match="broken.json") as raised:
        clrt.Scene.load(str(broken))
    assert "\n" not in str(raised.value)
    with pytest.raises(ValueError, match="camera: -2"):
        clrt.Scene.load(broken, camera=-2)


def test_bad_render_arguments(bunny):
    for kwargs, message in [(dict(width=0, height=4), r"width: 0 is not in \[1, 16384\]"),
                            (dict(width=4, height=4, spp=0), r"spp: 0 is not in \[1, 4096\]"),
                            (dict(width=4, height=4, depth=17), r"depth: 17 is not in \[0, 16\]"),
                            (dict(width=4, height=4, seed=-1), r"seed: -1 is not in"),
                            (dict(width=4, height=4, tile=(2, 2, 3, 1)), r"tile: \(2, 2, 3, 1\) is not a rectangle"),
                            (dict(width=4, height=4, tile=(0, 0, 1)), r"tile: expected shape")]:
        with pytest.raises(ValueError, match=message):
            bunny.render(device="host", **kwargs)


# (4) Renders: the command line's PNG, and the same image on every device.


def test_render_equals_command_line(tmp_path):
    image_module = pytest.importorskip("matplotlib.image")
    path = scene_path("mixed.json")
    png = tmp_path / "mixed.png"
    run_clrt("render", path, "-o", png, "--width", WIDTH, "--height", HEIGHT, "--spp", 2, "--device", "host")
    expected = np.round(image_module.imread(png) * 255).astype(np.uint8)
    scene = clrt.Scene.load(path)
    srgb = scene.render(WIDTH, HEIGHT, spp=2, device="host", srgb=True)
    assert srgb.shape == (HEIGHT, WIDTH, 3) and srgb.dtype == np.uint8
    np.testing.assert_array_equal(srgb, expected[:, :, :3], err_msg="render(srgb=True) differs from clrt render's PNG")
    linear = scene.render(WIDTH, HEIGHT, spp=2, device="host")
    assert linear.shape == (HEIGHT, WIDTH, 3) and linear.dtype == np.float32 and (linear >= 0).all()
    tile = scene.render(WIDTH, HEIGHT, spp=2, device="host", tile=(8, 4, 20, 10))
    np.testing.assert_array_equal(tile, linear[4:14, 8:28])
    if cl_available():
        np.testing.assert_array_equal(scene.render(WIDTH, HEIGHT, spp=2, device="cl"), linear,
                                      err_msg="the cl render differs from the host's")
        np.testing.assert_array_equal(scene.render(WIDTH, HEIGHT, spp=2, device="cl", srgb=True), srgb)


def test_progressive_samples_sum_to_the_render():
    """Samples rendered one at a time (first_sample), summed in order in float32 and scaled once,
    are render(spp=N) bit for bit, on the host and on OpenCL: what clrt view accumulates."""
    scene = clrt.Scene.load(scene_path("mixed.json"))
    n = 5
    for device in ["host"] + (["cl"] if cl_available() else []):
        total = np.zeros((HEIGHT, WIDTH, 3), dtype=np.float32)
        for k in range(n):
            total += scene.render(WIDTH, HEIGHT, device=device, first_sample=k)
        want = scene.render(WIDTH, HEIGHT, spp=n, device=device)
        np.testing.assert_array_equal(total * np.float32(1.0 / n), want,
                                      err_msg=f"{device}: the summed samples differ from spp={n}")
        # Sample 0 through the pixel centres is the one-sample render; later samples differ from it.
        assert not np.array_equal(scene.render(WIDTH, HEIGHT, device=device, first_sample=1),
                                  scene.render(WIDTH, HEIGHT, device=device))
    with pytest.raises(ValueError, match="first_sample"):
        scene.render(WIDTH, HEIGHT, device="host", first_sample=-1)


# (5) Input memory: contiguous float32 read in place, anything else converted, nothing written.


def test_float32_read_in_place():
    a = np.arange(12, dtype=np.float32).reshape(4, 3)
    assert np.shares_memory(clrt._as_float32(a), a)
    read_only = a.copy()
    read_only.flags.writeable = False
    assert np.shares_memory(clrt._as_float32(read_only), read_only)
    for other in (a.astype(np.float64), a.astype(np.int32), a[::2], a.T, a.astype(">f4")):
        converted = clrt._as_float32(other)
        assert converted.dtype == np.float32 and converted.flags.c_contiguous
        assert not np.shares_memory(converted, other)
        np.testing.assert_array_equal(converted, np.asarray(other, np.float32))


def test_views_and_dtypes_trace_alike(bunny):
    rays = bunny.camera_rays(WIDTH, HEIGHT)
    before = rays.copy()
    origins, directions, tmin, tmax = split(rays)  # strided views into the records
    expected = hits_as_records(bunny.intersect(origins.copy(), directions.copy(), tmin.copy(), tmax.copy(),
                                               device="host"))
    assert_hits_equal(bunny.intersect(origins, directions, tmin, tmax, device="host"), expected, "strided views")
    assert_hits_equal(bunny.intersect(origins.astype(np.float64), directions.astype(np.float64), tmin, tmax,
                                      device="host"), expected, "float64 input")
    assert_hits_equal(bunny.intersect(origins[::-1], directions[::-1], tmin[::-1], tmax[::-1], device="host"),
                      expected[::-1], "reversed views")
    contiguous = [np.ascontiguousarray(x) for x in (origins, directions)]
    for x in contiguous:
        x.flags.writeable = False
    assert_hits_equal(bunny.intersect(*contiguous, device="host"), expected, "read-only float32 input")
    bunny.intersect_rays(rays, device="host")
    bunny.occluded(origins, directions, device="host")
    np.testing.assert_array_equal(rays.view(np.uint32), before.view(np.uint32), err_msg="tracing wrote its input")
    ints = bunny.intersect([[0, 0, 10]], [[0, 0, -1]], device="host")
    assert np.isfinite(ints.t[0])
    lists = bunny.intersect([[0.0, 0.0, 10.0]], [[0.0, 0.0, -1.0]], device="host")
    assert_hits_equal(lists, hits_as_records(ints), "lists against int arrays")


def test_devices_cached_and_listed(bunny):
    listed = clrt.devices()
    assert isinstance(listed, list) and all("spec" in d and "name" in d for d in listed)
    spec, why = clrt.auto_device()
    assert (spec == "host" or spec.startswith("cl:")) and why
    host = clrt.Device("host")
    assert host.spec == "host" and host.layout == "wide" and "host" in host.name
    rays = bunny.camera_rays(WIDTH, HEIGHT)
    bunny.intersect_rays(rays, device="host")
    timings = clrt.Device("host").timings()  # another handle on the same cached device
    assert timings["rays"] == len(rays) and timings["call_ms"] >= timings["kernel_ms"] >= 0
    hits = bunny.intersect_rays(rays, device=clrt.Device("host", threads=1, layout="binary"))
    assert_hits_equal(bunny.intersect_rays(rays, device=host), hits_as_records(hits), "binary layout, one thread")
    assert host.prepare(bunny) == 0 and host.kernel_variant == ""
    # packets="auto": 8 neighbouring pixels of 64 span 5 degrees, beyond the cone; of 1280, 0.5
    assert host.walk.startswith("single rays (coherent: ")
    bunny.intersect_rays(bunny.camera_rays(1280, 720), device=host)
    assert re.match(r"packets of (8|16) \(coherent: ", host.walk)
    for mode in ("on", "off"):
        each = clrt.Device("host", packets=mode)
        assert_hits_equal(bunny.intersect_rays(rays, device=each), hits_as_records(hits), "packets " + mode)
        # camera rays come as image rows: the packets are pixel blocks of 4 columns
        on = r"packets of (8|16) \(packets on\), in 4x(2|4) pixel blocks of rows of %d rays" % WIDTH
        assert re.fullmatch(on if mode == "on" else r"single rays \(packets off\)", each.walk)
    clrt.clear_device_cache()  # handles keep their device
    assert_hits_equal(bunny.intersect_rays(rays, device=host), hits_as_records(hits), "after clear_device_cache")
    if cl_available():
        cl = clrt.Device("cl")
        assert cl.spec == "cl" and cl.prepare(bunny) >= 0 and cl.kernel_variant.startswith("single")
        assert_hits_equal(bunny.intersect_rays(rays, device=cl), hits_as_records(hits), "cl after prepare")


def test_timings_clock_on_every_device(bunny):
    """A kernel time is the device's or, with clock_note saying why, the host clock's: never 0."""
    rays = bunny.camera_rays(320, 180)
    host = clrt.Device("host")
    bunny.intersect_rays(rays, device=host)
    assert host.timings()["clock_note"] == "" and host.timings()["kernel_ms"] > 0
    if not cl_available():
        return
    for d in clrt.devices():
        if "oclgrind" in (d["platform_name"] + d["name"]).lower():
            continue
        device = clrt.Device(d["spec"])
        bunny.intersect_rays(rays, device=device)
        t = device.timings()
        assert t["kernel_ms"] > 0, (d["spec"], t)
        assert t["clock_note"] == "" or t["clock_note"].startswith("kernel time from the host clock: "), t
        if d["platform_name"] == "rusticl":  # Mesa 22.3's llvmpipe stamps its events 0, 1, 2, 3
            assert t["clock_note"] == "kernel time from the host clock: the device's profiling timestamps read 0", t


def test_save_and_load_built_scene(bunny, tmp_path):
    path = tmp_path / "bunny.clrt"
    bunny.save(path)
    rays = bunny.camera_rays(WIDTH, HEIGHT)
    assert_hits_equal(clrt.Scene.load(path).intersect_rays(rays, device="host"),
                      hits_as_records(bunny.intersect_rays(rays, device="host")), "the saved .clrt scene")


def test_gil_released_while_tracing(bunny):
    """Weak: a Python thread counts while the main thread traces, which it can only do without the GIL."""
    rays = np.tile(bunny.camera_rays(WIDTH, HEIGHT), (100, 1))
    count, done = [0], threading.Event()

    def counter():
        while not done.is_set():
            count[0] += 1

    thread = threading.Thread(target=counter)
    thread.start()
    try:
        before = count[0]
        bunny.intersect_rays(rays, device="host")
        during = count[0] - before
    finally:
        done.set()
        thread.join()
    assert during > 100, f"the counting thread advanced {during} times during the trace"


def test_threads_share_scenes_and_devices(bunny_arrays):
    vertices, faces = bunny_arrays
    scene = clrt.Scene.from_arrays(vertices, faces, transforms=np.stack([np.eye(4), rotation_y(90, [2, 0, 0], 1)]))
    rays = scene.camera_rays(WIDTH, HEIGHT)
    expected = hits_as_records(scene.intersect_rays(rays, device="host"))
    results, errors = [], []

    def trace():
        try:
            for _ in range(5):
                results.append(hits_as_records(scene.intersect_rays(rays, device="host")))
        except Exception as e:  # reported below
            errors.append(e)

    def change():
        try:
            for _ in range(5):  # the same transform again, applied: traces wait for the TLAS rebuild
                scene.set_transform(1, rotation_y(90, [2, 0, 0], 1))
                scene.update()
        except Exception as e:
            errors.append(e)

    threads = [threading.Thread(target=trace) for _ in range(3)] + [threading.Thread(target=change)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    # a trace between set_transform and update fails with clrt.Error; nothing else may go wrong
    assert all(isinstance(e, clrt.Error) and "update" in str(e) for e in errors), errors
    np.testing.assert_array_equal(scene.intersect_rays(rays, device="host").t, expected["t"])
    for r in results:
        np.testing.assert_array_equal(r["t"], expected["t"])
