#!/usr/bin/env bash
# tests/check_wheel.sh SOURCE BUILD WORK PYTHON - the wheel as a pip user meets it: PYTHON -m build
# makes it from SOURCE (pyproject.toml, setup.py) offline, reusing the CMake build directory BUILD
# (CLRT_BUILD_DIR: only the module target, already built, is brought up to date); its files are
# checked (the module, the stubs and py.typed, CMakeLists.txt's version); a fresh venv in WORK
# that sees the system's site-packages (Debian's numpy, which the wheel requires) installs it with
# pip --no-index; the README's Python example runs there in isolated mode (-I: no PYTHONPATH, no
# script folder on sys.path), so that only the installed clrt can be imported. Prints the wheel's
# size, the build and install times and the module's shared libraries, which must all be the
# system's.
set -euo pipefail
source=$1 build=$2 work=$3 python=$4
rm -rf "$work" && mkdir -p "$work"
ms() { echo $(( ($(date +%s%N) - $1) / 1000000 )); }

start=$(date +%s%N)
if ! (cd "$source" && CLRT_BUILD_DIR="$build" "$python" -m build --wheel --no-isolation --outdir "$work/dist") \
     > "$work/build.log" 2>&1; then
  tail -n 30 "$work/build.log" >&2
  echo "check_wheel: $python -m build --wheel failed" \
    "(python3-build, python3-setuptools, python3-wheel: scripts/setup.sh)" >&2
  exit 1
fi
echo "wheel build (CLRT_BUILD_DIR=$build): $(ms "$start") ms"
wheels=("$work"/dist/*.whl)
if [ "${#wheels[@]}" -ne 1 ] || [ ! -f "${wheels[0]}" ]; then
  echo "check_wheel: not one wheel in $work/dist: ${wheels[*]}" >&2; exit 1
fi
wheel=${wheels[0]}
echo "wheel: $(basename "$wheel"), $(stat -c %s "$wheel") bytes"

version=$(sed -n 's/^project(clrt VERSION \([0-9.]*\).*/\1/p' "$source/CMakeLists.txt")
"$python" - "$wheel" "$version" "$source/python/clrt.pyi" <<'EOF'
import sys, zipfile
wheel, version, stubs = sys.argv[1:]
with zipfile.ZipFile(wheel) as z:
    names = z.namelist()
    for n in names:
        print(f"  {n} {z.getinfo(n).file_size}")
    modules = [n for n in names if n.startswith("clrt.") and n.endswith(".so") and "/" not in n]
    assert len(modules) == 1, f"{wheel}: expected one top-level clrt*.so, found {modules}"
    for n in ("clrt/__init__.pyi", "clrt/py.typed"):
        assert n in names, f"{wheel}: no {n} (PEP 561: the stubs and their marker)"
    with open(stubs, "rb") as f:
        assert z.read("clrt/__init__.pyi") == f.read(), f"{wheel}: clrt/__init__.pyi is not {stubs}"
    assert not [n for n in names if n.startswith("clrt/") and n.endswith((".py", ".so"))], \
        f"{wheel}: clrt/ must hold only typing files (import clrt is the top-level module)"
    metadata = z.read(f"clrt-{version}.dist-info/METADATA").decode()
    assert f"\nVersion: {version}\n" in metadata, f"{wheel}: METADATA's version is not CMakeLists.txt's {version}"
EOF

start=$(date +%s%N)
"$python" -m venv --system-site-packages "$work/venv"
venv_python=$work/venv/bin/python
# No index, and no pip configuration (files or PIP_* variables: a find-links there would be
# another source): pip must find the dependency, numpy, among the packages the venv sees.
PIP_CONFIG_FILE=/dev/null "$venv_python" -m pip --isolated install --no-index --no-cache-dir \
  --disable-pip-version-check "$wheel" > "$work/pip.log" 2>&1 \
  || { cat "$work/pip.log" >&2; echo "check_wheel: pip install of $wheel failed" >&2; exit 1; }
echo "venv + pip install: $(ms "$start") ms"
site=$("$venv_python" -I -c 'import sysconfig; print(sysconfig.get_path("platlib"))')
for f in clrt/__init__.pyi clrt/py.typed; do
  [ -f "$site/$f" ] || { echo "check_wheel: $site/$f not installed" >&2; exit 1; }
done

module=$(find "$site" -maxdepth 1 -name 'clrt.*.so' -print -quit)
[ -n "$module" ] || { echo "check_wheel: no clrt*.so installed in $site" >&2; exit 1; }
# Every library the module needs must be a system one (no build tree, nothing missing).
libs=$(ldd "$module")
echo "ldd $module:"
echo "$libs"
case "$libs" in
  *"not found"*|*"$source"*|*"$build"*)
    echo "check_wheel: the installed module needs libraries outside the system" >&2; exit 1 ;;
esac
echo "NEEDED: $(readelf -d "$module" | sed -n 's/.*(NEEDED).*\[\(.*\)\]/\1/p' | tr '\n' ' ')"

awk -v marker="<!-- readme-python-example -->" -v fence='```python' '
  $0 == marker {found = 1; next}
  found == 1 && $0 == fence {found = 2; next}
  found == 2 && $0 == "```" {exit}
  found == 2 {print}' "$source/README.md" > "$work/readme_example.py"
if [ ! -s "$work/readme_example.py" ]; then
  echo "check_wheel: README.md has no python block after <!-- readme-python-example -->" >&2; exit 1
fi
cat > "$work/run_example.py" <<'EOF'
import os, runpy, sys
example, venv = sys.argv[1:]
runpy.run_path(example, run_name="__main__")
clrt = sys.modules["clrt"]
where = os.path.realpath(clrt.__file__)
assert where.startswith(os.path.realpath(venv) + os.sep), f"the example imported {where}, not the venv's clrt"
print(f"the example's clrt: {where}")
EOF
# The example's relative paths are the checkout's: run it there (-I keeps the folder off sys.path).
(cd "$source" && "$venv_python" -I -B "$work/run_example.py" "$work/readme_example.py" "$work/venv")
echo "check_wheel: OK"
