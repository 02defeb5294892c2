#!/usr/bin/env bash
# tests/check_install.sh BUILD SOURCE WORK - the installed package as a user meets it: installs
# BUILD into WORK/prefix (cmake --install), builds examples/consumer and the README's C++
# example against it with find_package(clrt), runs both on the bunny, and, where the Python
# module was built, runs the README's Python example with only the installed files on its path;
# runs the installed clrt command, which must link the installed libclrt.so.
# Prints the install footprint (files, bytes) and the consumer's configure + build time.
set -euo pipefail
build=$1 source=$2 work=$3 python=${4:-}
rm -rf "$work" && mkdir -p "$work"
prefix=$work/prefix
cmake --install "$build" --prefix "$prefix" > "$work/install.log"
files=$(find "$prefix" -type f | wc -l)
bytes=$(find "$prefix" -type f -printf '%s\n' | awk '{s += $1} END {print s}')
echo "install footprint: $files files, $bytes bytes under $prefix"
find "$prefix" -type f -printf '  %P %s\n' | sort

# The README's examples: the fenced blocks after the marker comments.
extract() {  # extract MARKER LANG OUT
  awk -v marker="<!-- $1 -->" -v fence="\`\`\`$2" '
    $0 == marker {found = 1; next}
    found == 1 && $0 == fence {found = 2; next}
    found == 2 && $0 == "```" {exit}
    found == 2 {print}' "$source/README.md" > "$3"
  if [ ! -s "$3" ]; then echo "check_install: README.md has no $2 block after <!-- $1 -->" >&2; exit 1; fi
}
extract readme-cpp-example cpp "$work/readme_example.cpp"

bunny=$source/assets/cache/bunny.obj
start=$(date +%s%N)
cmake -S "$source/examples/consumer" -B "$work/consumer" -DCMAKE_PREFIX_PATH="$prefix" \
  -DCLRT_README_EXAMPLE="$work/readme_example.cpp" -DCMAKE_BUILD_TYPE=Release > "$work/configure.log"
cmake --build "$work/consumer" -j2 > "$work/build.log"
end=$(date +%s%N)
echo "consumer configure + build: $(( (end - start) / 1000000 )) ms"
# Nothing of the build tree may be needed: the programs find libclrt.so through their RUNPATH
# in the prefix, and the library carries its kernels.
libs=$(ldd "$work/consumer/consumer")  # not piped into grep -q: under pipefail its early exit fails ldd
case "$libs" in
  *"$prefix/lib/libclrt.so"*) ;;
  *) echo "consumer does not link $prefix/lib/libclrt.so: $libs" >&2; exit 1 ;;
esac
(cd "$work" && "$work/consumer/consumer" "$bunny")
(cd "$work" && "$work/consumer/readme_example" "$bunny")
# The installed clrt command is a client of the same libclrt.so (RUNPATH $ORIGIN/../lib).
libs=$(ldd "$prefix/bin/clrt")
case "$libs" in
  *"libclrt.so.0 => $prefix/"*"lib/libclrt.so.0"*) ;;
  *) echo "the installed clrt does not link $prefix/lib/libclrt.so: $libs" >&2; exit 1 ;;
esac
"$prefix/bin/clrt" info "$bunny" > "$work/clrt_info.txt"
grep -q '^instances 1, lights 1$' "$work/clrt_info.txt" || { echo "installed clrt info: unexpected output" >&2; cat "$work/clrt_info.txt" >&2; exit 1; }

module=$(find "$prefix" -name 'clrt*.so' -path '*python*' -print -quit)
if [ -n "$python" ] && [ -n "$module" ]; then
  extract readme-python-example python "$work/readme_example.py"
  # The example's relative paths are the checkout's: run it there, with only the installed
  # module on the path.
  (cd "$source" && PYTHONPATH="$(dirname "$module")" PYTHONDONTWRITEBYTECODE=1 "$python" "$work/readme_example.py")
else
  echo "check_install: no Python module installed (or no interpreter given): the README's Python example not run"
fi
echo "check_install: OK"
