# Type stubs of the extension module clrt (python/clrt_module.cpp), written by hand: the wheel
# installs them as the package clrt/ (__init__.pyi and py.typed, PEP 561) beside the module.
# What each call does is in the module's docstrings (help(clrt.Scene.render)); here only the
# types. python/tests/test_stubs.py holds this file to the module: every public name, each
# signature's arguments and defaults against its docstring's first line, the keys of the dicts.
import os
from typing import Final, Literal, NamedTuple, TypedDict, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

_Path = str | os.PathLike[str]
_DeviceArg = str | Device

INVALID_ID: Final = 4294967295

class Error(RuntimeError): ...

# t, u, v are float32, and float64 from device="host:double"
class Hits(NamedTuple):
    t: NDArray[np.floating]
    u: NDArray[np.floating]
    v: NDArray[np.floating]
    instance: NDArray[np.uint32]
    primitive: NDArray[np.uint32]

class AllHits(NamedTuple):
    ray: NDArray[np.uint32]
    t: NDArray[np.float32]
    u: NDArray[np.float32]
    v: NDArray[np.float32]
    instance: NDArray[np.uint32]
    primitive: NDArray[np.uint32]

class _TraceTimings(TypedDict):
    rays: int
    pack_ms: float
    call_ms: float
    kernel_ms: float
    transfer_ms: float
    clock_note: str

class _FrameTimings(TypedDict):
    tlas_ms: float
    refit_ms: float
    rebuild_ms: float
    tlas_collapse_ms: float
    refits: int
    rebuilds: int

class _MeshInfo(TypedDict):
    name: str
    file: str
    triangles: int
    vertices: int
    references: int
    quality: str
    nodes: int
    leaves: int
    max_leaf: int
    depth: int
    sah_cost: float
    build_ms: float
    normals: bool
    uvs: bool

class _SceneInfo(TypedDict):
    path: str
    meshes: list[_MeshInfo]
    instances: int
    lights: int
    cameras: int
    unique_triangles: int
    instanced_triangles: int
    tlas: bool
    tlas_nodes: int
    tlas_leaves: int
    tlas_max_leaf: int
    tlas_depth: int
    tlas_sah_cost: float
    tlas_build_ms: float
    blas_build_ms: float
    memory_bytes: dict[str, int]
    node_bytes: int
    triangle_bytes: int
    tlas_bytes: int
    instance_bytes: int
    kernel_variant: str
    shading: str
    load_note: str

class _DeviceInfo(TypedDict):
    spec: str
    platform_name: str
    name: str
    type: str
    version: str
    c_version: str
    compute_units: int
    clock_mhz: int
    global_mem: int
    max_alloc: int
    local_mem: int
    max_work_group: int
    fp64: bool
    correctly_rounded_div: bool
    unified_memory: bool
    rank: str

class Device:
    def __init__(
        self, spec: str = "auto", threads: int = 0, layout: str | None = None, packets: str = "auto"
    ) -> None: ...
    @property
    def spec(self) -> str: ...
    @property
    def name(self) -> str: ...
    @property
    def why(self) -> str: ...
    @property
    def layout(self) -> str: ...
    @property
    def walk(self) -> str: ...
    @property
    def kernel_variant(self) -> str: ...
    @property
    def compile_ms(self) -> float: ...
    def prepare(self, scene: Scene) -> float: ...
    def timings(self) -> _TraceTimings: ...

def devices() -> list[_DeviceInfo]: ...
def auto_device() -> tuple[str, str]: ...
def clear_device_cache() -> None: ...
def _as_float32(a: ArrayLike) -> NDArray[np.float32]: ...

class Scene:
    def __init__(self, quality: str | None = None) -> None: ...
    @staticmethod
    def load(path: _Path, quality: str | None = None, camera: int = -1) -> Scene: ...
    @staticmethod
    def from_arrays(
        vertices: ArrayLike,
        faces: ArrayLike,
        transforms: ArrayLike | None = None,
        normals: ArrayLike | None = None,
        uvs: ArrayLike | None = None,
        quality: str | None = None,
    ) -> Scene: ...
    def add_mesh(
        self,
        vertices: ArrayLike,
        faces: ArrayLike,
        normals: ArrayLike | None = None,
        uvs: ArrayLike | None = None,
        quality: str | None = None,
        texture: str | None = None,
        name: str | None = None,
    ) -> int: ...
    def add_instance(
        self,
        mesh: int,
        transform: ArrayLike | None = None,
        color: ArrayLike = (0.8, 0.8, 0.8),
        mirror: float = 0.0,
        mask: int = 0xFFFFFFFF,
    ) -> int: ...
    def set_mask(self, instance: int, mask: int) -> None: ...
    def mask(self, instance: int) -> int: ...
    def set_transform(self, instance: int, transform: ArrayLike | None) -> None: ...
    def set_vertices(self, mesh: int, vertices: ArrayLike) -> None: ...
    def set_camera(self, eye: ArrayLike, target: ArrayLike, up: ArrayLike, fov_y: float = 45.0) -> None: ...
    def add_point_light(self, position: ArrayLike, intensity: ArrayLike) -> None: ...
    def add_directional_light(self, direction: ArrayLike, intensity: ArrayLike) -> None: ...
    def set_sky(self, top: ArrayLike, bottom: ArrayLike) -> None: ...
    def set_material(self, instance: int, color: ArrayLike, mirror: float = 0.0) -> None: ...
    def set_time(self, seconds: float) -> None: ...
    def update(self) -> _FrameTimings: ...
    @property
    def pending(self) -> bool: ...
    @property
    def mesh_count(self) -> int: ...
    @property
    def instance_count(self) -> int: ...
    @property
    def time(self) -> float: ...
    @property
    def fps(self) -> float: ...
    @property
    def animated(self) -> bool: ...
    def info(self) -> _SceneInfo: ...
    def save(self, path: _Path) -> None: ...
    def camera_rays(self, width: int, height: int) -> NDArray[np.float32]: ...
    def intersect(
        self,
        origins: ArrayLike,
        directions: ArrayLike,
        tmin: ArrayLike = 0.0,
        tmax: ArrayLike = ...,
        device: _DeviceArg = "auto",
        mask: ArrayLike | None = None,
    ) -> Hits: ...
    def intersect_all(
        self,
        origins: ArrayLike,
        directions: ArrayLike,
        tmin: ArrayLike = 0.0,
        tmax: ArrayLike = ...,
        max_hits: int | None = None,
        device: _DeviceArg = "auto",
        mask: ArrayLike | None = None,
    ) -> AllHits: ...
    def count_intersections(
        self,
        origins: ArrayLike,
        directions: ArrayLike,
        tmin: ArrayLike = 0.0,
        tmax: ArrayLike = ...,
        device: _DeviceArg = "auto",
        mask: ArrayLike | None = None,
    ) -> NDArray[np.uint32]: ...
    def contains(
        self, points: ArrayLike, device: _DeviceArg = "auto", mask: ArrayLike | None = None
    ) -> NDArray[np.bool_]: ...
    def occluded(
        self,
        origins: ArrayLike,
        directions: ArrayLike,
        tmin: ArrayLike = 0.0,
        tmax: ArrayLike = ...,
        device: _DeviceArg = "auto",
        mask: ArrayLike | None = None,
    ) -> NDArray[np.bool_]: ...
    def intersect_rays(self, rays: ArrayLike, device: _DeviceArg = "auto", mask: ArrayLike | None = None) -> Hits: ...
    def occluded_rays(
        self, rays: ArrayLike, device: _DeviceArg = "auto", mask: ArrayLike | None = None
    ) -> NDArray[np.bool_]: ...
    # srgb=False: linear RGB float32; srgb=True: the 8-bit sRGB bytes of clrt render's PNG.
    @overload
    def render(
        self,
        width: int,
        height: int,
        spp: int = 1,
        seed: int = 1,
        depth: int = 3,
        device: _DeviceArg = "auto",
        srgb: Literal[False] = False,
        tile: ArrayLike | None = None,
        first_sample: int = 0,
    ) -> NDArray[np.float32]: ...
    @overload
    def render(
        self,
        width: int,
        height: int,
        spp: int = 1,
        seed: int = 1,
        depth: int = 3,
        device: _DeviceArg = "auto",
        *,
        srgb: Literal[True],
        tile: ArrayLike | None = None,
        first_sample: int = 0,
    ) -> NDArray[np.uint8]: ...
    @overload
    def render(
        self,
        width: int,
        height: int,
        spp: int = 1,
        seed: int = 1,
        depth: int = 3,
        device: _DeviceArg = "auto",
        srgb: bool = False,
        tile: ArrayLike | None = None,
        first_sample: int = 0,
    ) -> NDArray[np.float32] | NDArray[np.uint8]: ...
