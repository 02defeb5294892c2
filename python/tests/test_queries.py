"""intersect_all, count_intersections, contains, masks and host:double against a NumPy brute
force in float64 and analytic shapes (the C++ suite tests_queries holds the full oracle cases)."""
import numpy as np
import pytest

import clrt

DEVICES = ["host", "cl"]


def uv_sphere(segments=24, rings=12):
    theta = np.linspace(0, np.pi, rings + 1)
    phi = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    v = [[0, 0, 1]]
    for t in theta[1:-1]:
        for p in phi:
            v.append([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)])
    v.append([0, 0, -1])
    v = np.array(v, dtype=np.float64)
    f = []
    for s in range(segments):
        f.append([0, 1 + s, 1 + (s + 1) % segments])
    for r in range(rings - 2):
        for s in range(segments):
            a, b = 1 + r * segments + s, 1 + r * segments + (s + 1) % segments
            c, d = a + segments, b + segments
            f += [[a, c, d], [a, d, b]]
    last = len(v) - 1
    base = 1 + (rings - 2) * segments
    for s in range(segments):
        f.append([base + s, last, base + (s + 1) % segments])
    return v, np.array(f, dtype=np.int64)


TRANSFORMS = [np.eye(4), np.diag([0.5, 0.5, 0.5, 1.0]), np.eye(4)]
TRANSFORMS[1][:3, 3] = [0.8, 0, 0]  # overlaps the first
TRANSFORMS[2][:3, 3] = [0, 2.5, 0]


@pytest.fixture(scope="module")
def spheres():
    v, f = uv_sphere()
    scene = clrt.Scene()
    mesh = scene.add_mesh(v, f)
    for m in TRANSFORMS:
        scene.add_instance(mesh, m)
    scene.update()
    return scene, v, f


def brute_force(v, f, origins, directions):
    """Every (ray, instance, primitive, t, min barycentric) of Moeller-Trumbore in float64."""
    out = []
    for inst, m in enumerate(TRANSFORMS):
        w = v @ m[:3, :3].T + m[:3, 3]
        a, b, c = w[f[:, 0]], w[f[:, 1]], w[f[:, 2]]
        e1, e2 = b - a, c - a
        for r, (o, d) in enumerate(zip(origins.astype(np.float64), directions.astype(np.float64))):
            p = np.cross(d, e2)
            det = np.einsum("ij,ij->i", e1, p)
            with np.errstate(divide="ignore", invalid="ignore"):
                inv = 1 / det
                s = o - a
                u = np.einsum("ij,ij->i", s, p) * inv
                q = np.cross(s, e1)
                vv = (q @ d) * inv
                t = np.einsum("ij,ij->i", e2, q) * inv
            ok = (det != 0) & (u >= 0) & (vv >= 0) & (u + vv <= 1) & (t > 0)
            for k in np.nonzero(ok)[0]:
                out.append((r, inst, int(k), t[k], min(u[k], vv[k], 1 - u[k] - vv[k])))
    return out


def random_rays(n, seed):
    rng = np.random.default_rng(seed)
    targets = rng.uniform([-1.2, -1.2, -1.2], [1.4, 3.6, 1.2], (n, 3))
    directions = rng.normal(size=(n, 3))
    return (targets - 4 * directions).astype(np.float32), directions.astype(np.float32)


@pytest.mark.parametrize("device", DEVICES)
def test_intersect_all_equals_brute_force(spheres, device):
    scene, v, f = spheres
    o, d = random_rays(300, 1)
    got = scene.intersect_all(o, d, device=device)
    want = brute_force(v, f, o, d)
    near_edge = {r for r, _, _, _, bary in want if bary < 1e-5}
    want_set = {(r, i, p) for r, i, p, _, _ in want if r not in near_edge}
    got_set = {(int(r), int(i), int(p)) for r, i, p in zip(got.ray, got.instance, got.primitive) if r not in near_edge}
    assert got_set == want_set
    assert len(want_set) > 300  # most rays cross several surfaces
    t_want = {(r, i, p): t for r, i, p, t, _ in want}
    for r, i, p, t in zip(got.ray, got.instance, got.primitive, got.t):
        if int(r) not in near_edge:
            assert abs(t - t_want[(int(r), int(i), int(p))]) <= 1e-5 * max(1.0, t)
    # sorted by ray, then t; the count is the list's length; the first hit is intersect's t
    keys = np.lexsort((got.t, got.ray))
    assert np.array_equal(keys, np.arange(len(got.t)))
    counts = scene.count_intersections(o, d, device=device)
    assert counts.dtype == np.uint32
    assert np.array_equal(counts, np.bincount(got.ray, minlength=len(o)))
    closest = scene.intersect(o, d, device=device)
    first = np.searchsorted(got.ray, np.arange(len(o)))
    has = counts > 0
    assert np.array_equal(np.isfinite(closest.t), has)
    assert np.allclose(closest.t[has], got.t[first[has]], rtol=1e-6)
    one = scene.intersect_all(o, d, max_hits=1, device=device)
    assert np.array_equal(one.ray, np.nonzero(has)[0])
    assert np.array_equal(one.t, got.t[first[has]])


def test_intersect_all_interval_and_hostile_rays(spheres):
    scene, _, _ = spheres
    o = np.float32([[0, 0, 5], [0, 0, 5], [np.nan, 0, 5], [0, 0, 5], [0, 0, 5]])
    d = np.float32([[0.01, 0.02, -1], [0.01, 0.02, -1], [0, 0, -1], [0, 0, 0], [0.01, 0.02, -1]])
    tmax = np.float32([np.inf, 5.0, np.inf, np.inf, 3.0])
    counts = scene.count_intersections(o, d, tmax=tmax)
    assert counts.tolist() == [2, 1, 0, 0, 0]  # the unit sphere at t ~ 4 and 6; the small one is off the ray
    empty = scene.intersect_all(np.zeros((0, 3), np.float32), np.zeros((0, 3), np.float32))
    assert len(empty.t) == 0


@pytest.mark.parametrize("device", DEVICES)
def test_masks(device):
    v, f = uv_sphere()
    scene = clrt.Scene()
    mesh = scene.add_mesh(v, f)
    for k, m in enumerate(TRANSFORMS):
        scene.add_instance(mesh, m, mask=[1, 2, 4][k])
    scene.update()
    assert [scene.mask(i) for i in range(3)] == [1, 2, 4]
    o, d = random_rays(400, 2)
    full = scene.intersect_all(o, d, device=device)
    for m in [1, 2, 3, 4, 6]:
        got = scene.intersect_all(o, d, device=device, mask=m)
        seen = np.isin(full.instance, [i for i in range(3) if (1 << i) & m])
        assert np.array_equal(got.ray, full.ray[seen])
        assert np.array_equal(got.primitive, full.primitive[seen])
    per_ray = (np.arange(len(o)) % 8).astype(np.uint32)
    hits = scene.intersect(o, d, device=device, mask=per_ray)
    assert np.all(hits.t[per_ray == 0] == np.inf)
    ok = hits.instance != clrt.INVALID_ID
    assert np.all((per_ray[ok] & (1 << hits.instance[ok].astype(np.int64))) != 0)
    occ = scene.occluded(o, d, device=device, mask=per_ray)
    assert np.array_equal(occ, np.isfinite(hits.t))
    assert np.array_equal(scene.count_intersections(o, d, device=device, mask=0), np.zeros(len(o), np.uint32))
    scene.set_mask(0, 0xFFFFFFFF)  # at once: no update
    want = np.bincount(full.ray[np.isin(full.instance, [0, 1])], minlength=len(o))
    assert np.array_equal(scene.count_intersections(o, d, device=device, mask=2), want)
    if device == "cl":
        assert "masks" in clrt.Device("cl").kernel_variant


def test_bad_masks(spheres):
    scene, _, _ = spheres
    o, d = random_rays(4, 3)
    for bad, match in [(-1, "not in 0 .. 4294967295"), (2**32, "not in 0 .. 4294967295"),
                       (np.zeros(3, np.uint32), "shape"), (0.5, "integer"), ("1", "integer")]:
        with pytest.raises(ValueError, match="mask: .*" + match):
            scene.intersect(o, d, mask=bad)
    with pytest.raises(ValueError, match="max_hits"):
        scene.intersect_all(o, d, max_hits=-1)
    with pytest.raises(ValueError, match="instance"):
        scene.set_mask(99, 1)
    with pytest.raises(ValueError, match="mask"):
        scene.add_instance(0, None, mask=-3)


@pytest.mark.parametrize("device", DEVICES)
def test_contains_against_analytic_shapes(device):
    v, f = uv_sphere(96, 48)
    scene = clrt.Scene()
    mesh = scene.add_mesh(v, f)
    scene.add_instance(mesh)
    box = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], np.float32) + [2, 0, 0]
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    faces = [[a, b, c] for a, b, c, _ in quads] + [[a, c, dd] for a, _, c, dd in quads]
    scene.add_instance(scene.add_mesh(box, np.array(faces)))
    scene.update()
    rng = np.random.default_rng(4)
    p = rng.uniform([-1.3, -1.3, -1.3], [3.3, 1.3, 1.3], (4000, 3))
    r = np.linalg.norm(p, axis=1)
    in_box = np.all((p >= [2, 0, 0]) & (p <= [3, 1, 1]), axis=1)
    box_margin = np.min(np.abs(np.concatenate([p - [2, 0, 0], p - [3, 1, 1]], axis=1)), axis=1)
    sure = (np.abs(r - 1) > 0.01) & (box_margin > 1e-3)  # the tessellated sphere lies within 0.01 of r = 1
    got = scene.contains(p.astype(np.float32), device=device)
    assert got.dtype == np.bool_
    want = (r < 1) | in_box
    assert np.array_equal(got[sure], want[sure])
    assert want[sure].sum() > 100


def test_double_precision_rays():
    v, f = uv_sphere(64, 32)
    scene = clrt.Scene()
    scene.add_instance(scene.add_mesh(v, f))
    scene.update()
    rng = np.random.default_rng(5)
    target = np.column_stack([rng.uniform(-0.5, 0.5, 200), rng.uniform(-0.5, 0.5, 200), np.full(200, 2.0)])
    d = np.column_stack([rng.uniform(-0.01, 0.01, 200), rng.uniform(-0.01, 0.01, 200), -np.ones(200)])
    o = target - 1e7 * d  # 1e7 units away: a float32 origin there is off by about 0.5
    hits = scene.intersect(o, d, device="host:double")
    assert hits.t.dtype == np.float64 and hits.u.dtype == np.float64
    near = scene.intersect(target - d, d, device="host:double")  # the same lines, 1e7 - 1 closer
    assert np.array_equal(np.isfinite(hits.t), np.isfinite(near.t))
    ok = np.isfinite(near.t)
    assert ok.sum() > 100
    assert np.max(np.abs((hits.t[ok] - (1e7 - 1)) - near.t[ok])) < 1e-6
    assert np.array_equal(scene.occluded(o, d, device="host:double"), ok)
    assert "double" in clrt.Device("host:double").name
