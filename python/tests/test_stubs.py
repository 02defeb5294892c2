"""The type stubs python/clrt.pyi against the module they describe, so that they cannot drift.

Parsed with ast, the stubs must name every public attribute of the module and of its classes,
and nothing public that the module lacks; what is a property or a static method must be one
in both. pybind11 keeps no argument names at run time (the module turns its signatures off),
so each function's arguments are held to the first line of its docstring, e.g.
`intersect(origins, directions, tmin=0.0, tmax=inf, device='auto') -> Hits`: the same names in
the same order, and the same defaults (`...` in the stubs only where the docstring's is not a
Python literal, as `inf`). The dicts the module returns must have the keys of their TypedDicts.
ctest runs these with the other Python tests (python:pytest).
"""
import ast
import os

import numpy as np
import pytest

import clrt

HERE = os.path.dirname(os.path.abspath(__file__))
STUBS = os.path.join(os.path.dirname(HERE), "clrt.pyi")


def public(names):
    return {n for n in names if not n.startswith("_")}


def stub_tree():
    with open(STUBS, encoding="utf-8") as f:
        return ast.parse(f.read(), STUBS)


def top_level(tree):
    """Every name the stubs bind at the top level (imports are not re-exported), by kind."""
    out = {}
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            out[node.name] = node
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            out[node.target.id] = node
        elif isinstance(node, ast.Assign):
            for target in node.targets:
                out[target.id] = node
    return out


def decorators(fn):
    return {d.id for d in fn.decorator_list if isinstance(d, ast.Name)}


def members(cls):
    """A stub class's functions by name, each a list of its overloads, and its field names."""
    functions, fields = {}, set()
    for node in cls.body:
        if isinstance(node, ast.FunctionDef):
            functions.setdefault(node.name, []).append(node)
        elif isinstance(node, ast.AnnAssign):
            fields.add(node.target.id)
    return functions, fields


STUB_NAMES = top_level(stub_tree())
STUB_CLASSES = {name: node for name, node in STUB_NAMES.items() if isinstance(node, ast.ClassDef)}
RUNTIME_CLASSES = sorted(n for n in public(dir(clrt)) if isinstance(getattr(clrt, n), type))


def stub_class(name):
    if name not in STUB_CLASSES:
        pytest.fail(f"clrt.pyi has no class {name}")
    return STUB_CLASSES[name]


def test_module_names():
    in_module, in_stubs = public(dir(clrt)), public(STUB_NAMES)
    assert in_module - in_stubs == set(), f"clrt.pyi lacks {sorted(in_module - in_stubs)}"
    extra = in_stubs - in_module
    assert extra == set(), f"clrt.pyi names {sorted(extra)}, which clrt has not"
    # Private functions in the stubs (_as_float32) must exist too; private classes and aliases
    # (the TypedDicts, _Path) are the stubs' own.
    for name, node in STUB_NAMES.items():
        if isinstance(node, ast.FunctionDef):
            assert callable(getattr(clrt, name, None)), f"clrt.pyi has {name}(), which clrt has not"


@pytest.mark.parametrize("name", RUNTIME_CLASSES)
def test_class_members(name):
    cls = getattr(clrt, name)
    functions, fields = members(stub_class(name))
    in_class, in_stubs = public(vars(cls)), public(functions) | fields
    assert in_class - in_stubs == set(), f"clrt.pyi's {name} lacks {sorted(in_class - in_stubs)}"
    extra = in_stubs - in_class
    assert extra == set(), f"clrt.pyi's {name} has {sorted(extra)}, which clrt.{name} has not"
    for member, overloads in functions.items():
        if member not in vars(cls):
            continue
        runtime_kind = type(vars(cls)[member])
        stub_kinds = {k for k in ("property", "staticmethod") if k in decorators(overloads[0])}
        expected = {property: {"property"}, staticmethod: {"staticmethod"}}.get(runtime_kind, set())
        assert stub_kinds == expected, (
            f"clrt.{name}.{member} is a {runtime_kind.__name__}; clrt.pyi: {stub_kinds or 'a method'}")


def doc_signature(obj, name):
    """The argument names and defaults of `name(a, b=1) -> T`, the first line of obj's docstring."""
    line = (obj.__doc__ or "").split("\n")[0].split(" -> ")[0]
    call = ast.parse(line, mode="eval").body
    assert isinstance(call, ast.Call) and isinstance(call.func, ast.Name) and call.func.id == name, (
        f"{name}: the docstring does not start with its signature: {line!r}")
    return [(a.id, None) for a in call.args] + [(k.arg, k.value) for k in call.keywords]


def stub_signature(fn):
    args = fn.args
    positional = args.posonlyargs + args.args
    if "staticmethod" not in decorators(fn) and positional and positional[0].arg == "self":
        positional = positional[1:]
    defaults = [None] * (len(positional) - len(args.defaults)) + list(args.defaults)
    return list(zip([a.arg for a in positional], defaults)) + [
        (a.arg, d) for a, d in zip(args.kwonlyargs, args.kw_defaults)]


def literal(node):
    try:
        return True, ast.literal_eval(node)
    except ValueError:
        return False, None


def check_signature(where, doc, overloads):
    names = [n for n, _ in doc]
    with_default = set()
    for fn in overloads:
        stub = stub_signature(fn)
        stub_names = [n for n, _ in stub]
        assert stub_names == names, f"{where}: clrt.pyi's arguments {stub_names}, the docstring's {names}"
        for (arg, doc_default), (_, stub_default) in zip(doc, stub):
            if stub_default is None:
                continue
            with_default.add(arg)
            assert doc_default is not None, f"{where}: clrt.pyi gives {arg} a default, the docstring none"
            is_literal, value = literal(doc_default)
            if isinstance(stub_default, ast.Constant) and stub_default.value is Ellipsis:
                assert not is_literal, f"{where}: {arg}=... in clrt.pyi, the docstring's default {value!r}"
            else:
                assert is_literal and literal(stub_default) == (True, value), (
                    f"{where}: {arg}={ast.unparse(stub_default)} in clrt.pyi, "
                    f"{ast.unparse(doc_default)} in the docstring")
    lacking = {n for n, d in doc if d is not None} - with_default
    assert not lacking, f"{where}: the docstring gives {sorted(lacking)} defaults, clrt.pyi none"


def test_function_signatures():
    for name, node in STUB_NAMES.items():
        if isinstance(node, ast.FunctionDef) and not name.startswith("_") and hasattr(clrt, name):
            check_signature(f"clrt.{name}", doc_signature(getattr(clrt, name), name), [node])


@pytest.mark.parametrize("name", RUNTIME_CLASSES)
def test_method_signatures(name):
    cls = getattr(clrt, name)
    functions, _ = members(stub_class(name))
    for member, overloads in functions.items():
        if member not in vars(cls) or isinstance(vars(cls)[member], property):
            continue  # test_class_members says what differs
        if member == "__init__":
            doc = doc_signature(cls.__init__, name)
        else:
            doc = doc_signature(getattr(cls, member), member)
        real = [fn for fn in overloads if "overload" in decorators(fn)] or overloads
        check_signature(f"clrt.{name}.{member}", doc, real)


def typed_dict_keys(name):
    return {n.target.id for n in STUB_CLASSES[name].body if isinstance(n, ast.AnnAssign)}


def check_keys(name, value):
    keys, stub = set(value), typed_dict_keys(name)
    assert keys == stub, f"clrt.pyi's {name}: missing {sorted(keys - stub)}, not returned {sorted(stub - keys)}"


def test_returned_dicts():
    vertices = np.float32([[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    scene = clrt.Scene()
    scene.add_instance(scene.add_mesh(vertices, [[0, 1, 2]]))
    check_keys("_FrameTimings", scene.update())
    info = scene.info()
    check_keys("_SceneInfo", info)
    check_keys("_MeshInfo", info["meshes"][0])
    device = clrt.Device("host")
    scene.intersect([[0.2, 0.2, 1]], [[0, 0, -1]], device=device)
    check_keys("_TraceTimings", device.timings())


def test_device_info_dicts():
    listed = clrt.devices()
    if not listed:
        if os.environ.get("CLRT_REQUIRE_OPENCL") == "1":
            pytest.fail("no OpenCL device, and CLRT_REQUIRE_OPENCL=1")
        pytest.skip("no OpenCL device: clrt.devices() is empty")
    for d in listed:
        check_keys("_DeviceInfo", d)
