#!/usr/bin/env python3
"""Prints the README's performance table (Markdown) from `clrt bench --json` output, or the
build-quality table of docs/build-quality.md from `clrt bench --quality ... --json` output.

Usage: scripts/bench_table.py out/bench.json
Rates are the medians of the run; (x E) is the rate over Embree's single-ray rate on the same
rays, shown for the wide layout (the default); the error columns are the camera rays' and the
shadow rays'. A second table gives issue #23's goal ratios.
"""
import json
import sys

KINDS = ("camera", "shadow", "diffuse")
NAMES = {"host float (2 threads)": "host, binary", "host float, wide (2 threads)": "host, wide",
         "host float, wide, packets (2 threads)": "host, wide, packets",
         "host float, compressed (2 threads)": "host, compressed"}


def label(name):
    if name in NAMES:
        return NAMES[name]
    if name.startswith("embree"):
        packets = name.split(", ")[1].split(" (")[0] if ", packets" in name else ""
        return "Embree " + name.split()[1].split(".")[0] + (", " + packets if packets else "")
    if name.startswith("cl:"):
        parts = name.split()
        if parts[1] == "wide," and parts[2] == "packets":
            return "PoCL, wide, packets of 8"
        layout = parts[1] if parts[1] in ("wide", "compressed") else "binary"
        return "PoCL, " + layout
    return name


def rate(x):
    return f"{x:.2f}" if x < 10 else f"{x:.1f}"


def sci(x):
    return "0" if x == 0 else f"{x:.1e}"


def quality_table(doc):
    print("| mesh | build | build ms | SAH | wide SAH | refs/tri | host camera | host shadow | PoCL camera | PoCL shadow |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for scene in doc["quality"]:
        name = scene["scene"].split("/")[-1].replace(".obj", "")
        first = True
        for l in scene["levels"]:
            t = l["tracers"]
            host = t[0]["kinds"]
            cl = t[1]["kinds"] if len(t) > 1 else None
            cells = [rate(host["camera"]["mrays_median"]), rate(host["shadow"]["mrays_median"])]
            cells += [rate(cl["camera"]["mrays_median"]), rate(cl["shadow"]["mrays_median"])] if cl else ["-", "-"]
            print(f"| {name if first else ''} | {l['quality']} | {l['build_ms_median']:.1f} | {l['sah']:.2f} | "
                  f"{l['wide_sah']:.2f} | {l['references_per_triangle']:.3f} | " + " | ".join(cells) + " |")
            first = False
        for e in scene["embree"]:
            label = "Embree high" if " high" in e["name"] else "Embree medium"
            print(f"|  | {label} | {e['build_ms_median']:.1f} | | | | {rate(e['kinds']['camera']['mrays_median'])} | "
                  f"{rate(e['kinds']['shadow']['mrays_median'])} | | |")
    print()
    for scene in doc["quality"]:
        name = scene["scene"].split("/")[-1].replace(".obj", "")
        parts = []
        for b in scene.get("break_even", []):
            if b["from"] == "medium" or (b["from"] == "fast" and b["to"] == "medium"):
                r = "never" if b["rays"] is None else f"{b['rays'] / 1e6:.3g} M rays"
                parts.append(f"{b['from']} to {b['to']} {r}")
        print(f"- {name}: " + "; ".join(parts))


def main(path):
    doc = json.load(open(path))
    if "quality" in doc:
        quality_table(doc)
        return
    print("| scene | tracer | camera Mrays/s | shadow | diffuse | camera hit/miss differs | id differs | occl. flips |")
    print("|---|---|---|---|---|---|---|---|")
    for scene in doc["scenes"]:
        tracers = [t for t in scene["tracers"] if not t["name"].startswith("host double")]
        embree = next((t for t in tracers if t["name"].startswith("embree") and "packets" not in t["name"]), None)
        first = True
        for t in tracers:
            cells = []
            for k in KINDS:
                r = t["kinds"][k]["mrays_median"]
                cell = rate(r)
                if embree and ("wide" in t["name"] or t["name"].startswith("cl:")) and "compressed" not in t["name"]:
                    cell += f" ({r / embree['kinds'][k]['mrays_median']:.2f}x E)"
                cells.append(cell)
            cam, sh = t["kinds"]["camera"]["error"], t["kinds"]["shadow"]["error"]
            b = scene["build"]
            n = b["instances"]
            title = f"{scene['scene'].split('/')[-1]} ({n} instance{'s' if n != 1 else ''})" if first else ""
            first = False
            print(f"| {title} | {label(t['name'])} | " + " | ".join(cells) +
                  f" | {sci(cam['hit_miss_differs'])} | {sci(cam['id_differs'])} | {sci(sh['occlusion_flips'])} |")
    goals(doc)


def goals(doc):
    """The ratios of issue #23's goals, per scene: host camera rays (the faster of the single-ray
    and the packet walk) over Embree's best mode; host shadow and diffuse rays over Embree's
    single ray (shadow also over its best mode); PoCL (the faster of its two wide kernels) over
    the host (the faster of its two walks) on camera and shadow rays."""
    print()
    print("| scene | host camera / Embree best | host shadow / Embree 1 (/ best) | host diffuse / Embree 1 | PoCL / host camera | PoCL / host shadow |")
    print("|---|---|---|---|---|---|")
    for scene in doc["scenes"]:
        t = {label(x["name"]): x["kinds"] for x in scene["tracers"]}
        m = lambda name, k: t[name][k]["mrays_median"] if name in t else float("nan")
        emb = [n for n in t if n.startswith("Embree")]
        if not emb:
            continue
        e1 = next(n for n in emb if "packets" not in n)
        best = lambda k: max(m(n, k) for n in emb)
        host = lambda k: max(m("host, wide", k), m("host, wide, packets", k))
        pocl = lambda k: max(m("PoCL, wide", k), m("PoCL, wide, packets of 8", k))
        name = scene["scene"].split("/")[-1]
        print(f"| {name} | {host('camera') / best('camera'):.2f} | {host('shadow') / m(e1, 'shadow'):.2f} "
              f"({host('shadow') / best('shadow'):.2f}) | {host('diffuse') / m(e1, 'diffuse'):.2f} | "
              f"{pocl('camera') / host('camera'):.2f} | {pocl('shadow') / host('shadow'):.2f} |")


if __name__ == "__main__":
    main(sys.argv[1])
