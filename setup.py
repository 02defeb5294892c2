"""The wheel's build step (pyproject.toml names setuptools as the backend).

CMake configures this checkout and builds the module target clrt_python (python/CMakeLists.txt):
one extension module clrt*.so holding the library's objects, so the wheel needs no libclrt.so.
The wheel gets it at the top level, where `import clrt` finds it as in build/python/, beside a
folder clrt/ of typing files only (PEP 561: __init__.pyi, from python/clrt.pyi, and py.typed),
which type checkers and editors read and the import system passes over (a folder without
__init__.py loses to a module of the same name).

Environment:
  CLRT_BUILD_DIR    an existing CMake build directory to build the target in (incremental; its
                    options, e.g. CLRT_NATIVE, are the wheel's), setuptools' files in its wheel/.
                    Unset: a Release build of its own, configured with -DCLRT_NATIVE=OFF, and
                    setuptools' files, all under build-wheel/.
  CLRT_CMAKE_ARGS   more arguments for that configure (a change starts its cache afresh), e.g.
                    -DCMAKE_CXX_FLAGS=-march=x86-64-v3 (a wheel for CPUs with AVX2 alone) or
                    -DCLRT_NATIVE=ON (for CPUs like the build machine's): docs/library.md says
                    what the host tracer gains.
  CMAKE_BUILD_PARALLEL_LEVEL  build jobs (default: the CPU count).
"""
import os
import re
import shlex
import subprocess
import sys
import sysconfig

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

ROOT = os.path.dirname(os.path.abspath(__file__))


def reused_build_dir():
    """CLRT_BUILD_DIR, checked; None when unset."""
    path = os.environ.get("CLRT_BUILD_DIR")
    if not path:
        return None
    path = os.path.abspath(path)
    if not os.path.isfile(os.path.join(path, "CMakeCache.txt")):
        raise SystemExit(f"CLRT_BUILD_DIR={path}: not a configured CMake build directory")
    return path


REUSED_BUILD_DIR = reused_build_dir()
# setuptools' own files (build_temp, build_lib, egg_info's metadata).
BUILD_BASE = os.path.join(REUSED_BUILD_DIR or ROOT, "wheel" if REUSED_BUILD_DIR else "build-wheel")


def cmake_version():
    """project(clrt VERSION X.Y.Z) of CMakeLists.txt: the one place the version is written."""
    path = os.path.join(ROOT, "CMakeLists.txt")
    with open(path, encoding="utf-8") as f:
        match = re.search(r"^project\(\s*clrt\s+VERSION\s+([0-9][0-9.]*)", f.read(), re.MULTILINE)
    if not match:
        raise SystemExit(f"{path}: no project(clrt VERSION ...) line")
    return match.group(1)


def run(command):
    print("setup.py: " + shlex.join(command), flush=True)
    if subprocess.call(command) != 0:
        raise SystemExit(f"setup.py: {command[0]} {command[1]} failed (output above)")


class CMakeBuild(build_ext):
    """Builds the extension with CMake and lays out the wheel's typing files."""

    def build_extension(self, ext):
        build_dir = REUSED_BUILD_DIR
        if not build_dir:
            # build_temp names the platform and interpreter: a wheel for another Python gets
            # its own CMake tree.
            build_dir = os.path.abspath(os.path.join(self.build_temp, "cmake"))
            configure = ["cmake", "-S", ROOT, "-B", build_dir, "-DCMAKE_BUILD_TYPE=Release",
                         "-DCLRT_NATIVE=OFF", "-DCLRT_PYTHON=ON", f"-DPython3_EXECUTABLE={sys.executable}",
                         *shlex.split(os.environ.get("CLRT_CMAKE_ARGS", ""))]
            # The cache keeps every -D of earlier configures: when the arguments change, start
            # it afresh, so that a wheel is built with exactly the ones given now.
            stamp = os.path.join(build_dir, "clrt_wheel_configure.txt")
            if os.path.isfile(stamp) and open(stamp, encoding="utf-8").read() != shlex.join(configure):
                os.remove(os.path.join(build_dir, "CMakeCache.txt"))
            run(configure)
            with open(stamp, "w", encoding="utf-8") as f:
                f.write(shlex.join(configure))
        jobs = os.environ.get("CMAKE_BUILD_PARALLEL_LEVEL") or str(os.cpu_count() or 1)
        run(["cmake", "--build", build_dir, "--target", "clrt_python", "--parallel", jobs])
        # The module's name carries the interpreter's ABI: a build directory configured for
        # another Python has none by this name.
        module = os.path.join(build_dir, "python", "clrt" + sysconfig.get_config_var("EXT_SUFFIX"))
        if not os.path.isfile(module):
            raise SystemExit(f"{module}: not built (is {build_dir} configured for {sys.executable}?)")
        target = self.get_ext_fullpath(ext.name)
        self.mkpath(os.path.dirname(target))
        self.copy_file(module, target)
        stubs = os.path.join(self.build_lib, "clrt")
        self.mkpath(stubs)
        self.copy_file(os.path.join(ROOT, "python", "clrt.pyi"), os.path.join(stubs, "__init__.pyi"))
        with open(os.path.join(stubs, "py.typed"), "w", encoding="utf-8"):
            pass

    def get_outputs(self):
        stubs = os.path.join(self.build_lib, "clrt")
        return super().get_outputs() + [os.path.join(stubs, "__init__.pyi"), os.path.join(stubs, "py.typed")]


# egg_info writes its metadata there, not into the checkout, and wants the folder to exist.
os.makedirs(BUILD_BASE, exist_ok=True)
setup(
    version=cmake_version(),
    ext_modules=[Extension("clrt", sources=[])],
    packages=[],
    cmdclass={"build_ext": CMakeBuild},
    options={"build": {"build_base": BUILD_BASE}, "egg_info": {"egg_base": BUILD_BASE}},
)
