#!/bin/bash
# tests/check_view.sh CLRT SOURCE WORK CASE - clrt view in a real window: a virtual X server
# (Debian's xvfb) and real X input events (xdotool). Cases:
#   open        the window opens, a script presses Esc: exit 0; --help lists the controls; an
#               .obj, a .glb and a .clrt open too
#   progressive after N still frames the screenshot equals clrt render --spp N, byte for byte,
#               on the host and on the first OpenCL device
#   xkey        a key pressed through X (not the script) moves the camera one step forward: the
#               screenshot changes and the printed camera moved by the printed step
#   runner      Tab switches to the next runner (an OpenCL device)
#   animated    an animated scene advances while it plays
#   fallback    a device that fails while the window is open: the error on stderr, then the
#               host tracer renders on; exit 0
#   refusals    no display: one line, exit 1; a bad script: one line naming it, exit 1
set -euo pipefail
clrt=$1 source=$2 work=$3 case=$4
rm -rf "$work" && mkdir -p "$work"
cd "$work"
scene=$source/assets/scenes/default.json
fail() { echo "check_view $case: $*" >&2; exit 1; }
# One X server per run; -a picks a free display number.
xrun() { xvfb-run -a -s "-screen 0 1280x1024x24" "$@"; }
size=(--width 160 --height 90)

case $case in
open)
  printf 'frames 2\nkey h\nkey escape\n' > esc.txt
  xrun "$clrt" view "$scene" "${size[@]}" --device host --script esc.txt > out.txt
  grep -q 'Esc            quit' out.txt || fail "H printed no controls: $(cat out.txt)"
  "$clrt" view --help | grep -q 'Tab            next runner' || fail "--help lists no controls"
  # Every kind of scene clrt loads: a mesh, glTF (assimp's export of it) and a built .clrt.
  assimp export "$source/assets/textured_box.obj" box.glb > /dev/null
  cp "$source/assets/checker.png" .  # the .glb names its texture beside it
  "$clrt" build "$scene" -o built.clrt > /dev/null
  for s in "$source/assets/textured_box.obj" box.glb built.clrt; do
    xrun "$clrt" view "$s" "${size[@]}" --device host --exit-after 2 --screenshot "kind.png" > /dev/null
    grep -q '"spp": 2' kind.png.json || fail "$s: $(cat kind.png.json)"
  done
  ;;
progressive)
  for device in host cl; do
    xrun "$clrt" view "$scene" "${size[@]}" --device "$device" --exit-after 6 --screenshot "view_$device.png" > /dev/null
    "$clrt" render "$scene" "${size[@]}" --device "$device" --spp 6 -o "render_$device.png" > /dev/null
    cmp "view_$device.png" "render_$device.png" || fail "$device: 6 still frames differ from clrt render --spp 6"
    grep -q '"spp": 6' "view_$device.png.json" || fail "$device: the sidecar says $(cat "view_$device.png.json")"
  done
  cmp view_host.png view_cl.png || fail "the host and the device views differ"
  ;;
xkey)
  # The script takes a screenshot and prints the camera, waits for the X key, then does both
  # again and quits. The key comes from xdotool, through the X server, once the first shot is there.
  printf 'frames 2\nkey c\nkey p\nsleep 8\nframes 1\nkey c\nkey p\nkey escape\n' > x.txt
  cat > drive.sh <<EOF
"$clrt" view "$scene" ${size[*]} --device host --script x.txt --screenshot shot.png > out.txt &
viewer=\$!
for i in \$(seq 100); do [ -s shot_000.png.json ] && break; sleep 0.1; done
id=\$(xdotool search --name 'clrt view' | head -1)
xdotool windowfocus "\$id" key w
wait \$viewer
EOF
  xrun bash drive.sh
  [ -s shot_001.png ] || fail "no second screenshot: $(cat out.txt)"
  if cmp -s shot_000.png shot_001.png; then fail "the X key changed nothing on screen"; fi
  /usr/bin/python3 - out.txt <<'EOF'
import json, math, re, sys
text = open(sys.argv[1]).read()
step = float(re.search(r"step ([0-9.e+-]+)", text).group(1))
cams = [json.loads(m) for m in re.findall(r'"camera": (\{.*\})', text)]
assert len(cams) == 2, text
a, b = cams
f = [t - e for t, e in zip(a["target"], a["eye"])]
n = math.sqrt(sum(x * x for x in f))
want = [e + step * x / n for e, x in zip(a["eye"], f)]
err = max(abs(w - g) for w, g in zip(want, b["eye"]))
assert err <= 1e-6 * max(1.0, n), f"eye {b['eye']}, expected {want} (one step of {step} forward)"
print(f"check_view xkey: the eye moved one step ({step}) forward: {a['eye']} -> {b['eye']}")
EOF
  ;;
runner)
  printf 'frames 2\nkey p\nkey tab\nframes 2\nkey p\nkey escape\n' > tab.txt
  xrun "$clrt" view "$scene" "${size[@]}" --device host --script tab.txt --screenshot tab.png > out.txt
  grep -q '"device": "host' tab_000.png.json || fail "first runner: $(cat tab_000.png.json)"
  grep -q '"device": "cl:' tab_001.png.json || fail "after Tab: $(cat tab_001.png.json)"
  grep -q '^runner: cl:' out.txt || fail "no runner line: $(cat out.txt)"
  ;;
animated)
  cat > anim.json <<EOF
{"meshes": [{"name": "box", "file": "$source/assets/textured_box.obj"}],
 "instances": [{"mesh": "box", "motion": {"spin": [0, 1, 0, 90]}}],
 "camera": {"eye": [0, 2, 5], "target": [0, 0, 0]}, "fps": 24}
EOF
  printf 'sleep 1\nframes 2\nkey p\nkey escape\n' > play.txt
  xrun "$clrt" view anim.json "${size[@]}" --device host --script play.txt --screenshot anim.png > out.txt
  /usr/bin/python3 -c "
import json, sys
t = json.load(open('anim_000.png.json'))['time']
assert t >= 0.5, f'the animation stood still: time {t} after a second of playing'
print('check_view animated: time', t)"
  ;;
fallback)
  # PoCL's POCL_MEMORY_LIMIT=1 caps one buffer at 256 MiB: the shadow rays of 16 lights at
  # 1024 x 600 do not fit on the device, and fit in the host's memory.
  lights=$(/usr/bin/python3 -c "import json; print(json.dumps([{'type': 'point', 'position': [i - 8, 6, 4], 'intensity': [3, 3, 3]} for i in range(16)]))")
  cat > lights.json <<EOF
{"meshes": [{"name": "box", "file": "$source/assets/textured_box.obj"}], "instances": [{"mesh": "box"}],
 "camera": {"eye": [0, 2, 5], "target": [0, 0, 0]}, "lights": $lights}
EOF
  POCL_MEMORY_LIMIT=1 "$clrt" devices | grep -q 'max allocation 256 MiB' || { echo "SKIPPED: the first OpenCL device does not take POCL_MEMORY_LIMIT"; exit 77; }
  set +e
  POCL_MEMORY_LIMIT=1 xrun "$clrt" view lights.json --width 1024 --height 600 --device cl:0:0 --exit-after 1 \
    --screenshot fb.png > out.txt 2> err.txt
  status=$?
  set -e
  [ $status -eq 0 ] || fail "exit $status: $(cat err.txt)"
  grep -q '^clrt view: cl:0:0.*out of device memory.*; falling back to the host tracer$' err.txt || fail "stderr: $(cat err.txt)"
  grep -q '"device": "host' fb.png.json || fail "the frame after the failure: $(cat fb.png.json)"
  ;;
refusals)
  set +e
  env -u DISPLAY -u WAYLAND_DISPLAY "$clrt" view "$scene" > out.txt 2> err.txt
  status=$?
  set -e
  [ $status -eq 1 ] || fail "no display: exit $status"
  [ "$(wc -l < err.txt)" -eq 1 ] || fail "no display: $(cat err.txt)"
  grep -q '^clrt: view: no display (DISPLAY is not set); clrt render writes images without one$' err.txt || fail "no display: $(cat err.txt)"
  printf 'frames 2\nkey zz\n' > bad.txt
  set +e
  xrun "$clrt" view "$scene" "${size[@]}" --device host --script bad.txt > out.txt 2> err.txt
  status=$?
  set -e
  [ $status -eq 1 ] || fail "bad script: exit $status"
  grep -q "^clrt: bad.txt:2: unknown key 'zz'" err.txt || fail "bad script: $(cat err.txt)"
  ;;
*) fail "unknown case" ;;
esac
echo "check_view $case: OK"
