#!/usr/bin/python3
"""Plots a `clrt bench --json` file: error against run time (one point per tracer and ray
kind) and Mrays/s per tracer; for a `clrt bench --quality ...` file, build time against
camera Mrays/s per build quality and scene, Embree medium and high beside them. Uses
Debian's python3-matplotlib (hence /usr/bin/python3).
Usage: scripts/plot_bench.py bench.json out.png"""
import json
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt


def plot_quality(data, out):
    fig, axes = plt.subplots(1, 2, figsize=(13, 5))
    for scene in data["quality"]:
        name = scene["scene"].split("/")[-1].replace(".obj", "")
        for col, kind in enumerate(("camera", "shadow")):
            xs = [l["build_ms_median"] for l in scene["levels"]]
            ys = [l["tracers"][0]["kinds"][kind]["mrays_median"] for l in scene["levels"]]
            line = axes[col].plot(xs, ys, "o-", label=name)[0]
            for l, x, y in zip(scene["levels"], xs, ys):
                axes[col].annotate(l["quality"][0], (x, y), fontsize=7, xytext=(3, 3), textcoords="offset points")
            ex = [e["build_ms_median"] for e in scene["embree"]]
            ey = [e["kinds"][kind]["mrays_median"] for e in scene["embree"]]
            axes[col].plot(ex, ey, "x--", color=line.get_color(), alpha=0.6)
    for col, kind in enumerate(("camera", "shadow")):
        axes[col].set_xscale("log")
        axes[col].set_xlabel("BLAS build ms (median; collapse included)")
        axes[col].set_ylabel(f"host wide {kind} Mrays/s (median)")
        axes[col].set_title(f"build quality f/m/h (o) and Embree medium/high (x): {kind} rays")
        axes[col].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print("wrote", out)


def main():
    data = json.load(open(sys.argv[1]))
    out = sys.argv[2]
    if "quality" in data:
        plot_quality(data, out)
        return
    scenes = data["scenes"]
    fig, axes = plt.subplots(len(scenes), 2, figsize=(13, 4.2 * len(scenes)), squeeze=False)
    markers = {"camera": "o", "shadow": "s", "diffuse": "^"}
    for row, scene in enumerate(scenes):
        ax_err, ax_rate = axes[row]
        names = []
        for t in scene["tracers"]:
            name = t["name"].split(" (")[0][:28]
            names.append(name)
            for kind, k in t["kinds"].items():
                ms = k["kernel_ms_median"]
                err = max(k["error"]["mean_rel_t_error"], 1e-12)
                ax_err.scatter(ms, err, marker=markers.get(kind, "x"), label=f"{name} {kind}")
        ax_err.set_xscale("log")
        ax_err.set_yscale("log")
        ax_err.set_xlabel("trace time per batch, ms (median)")
        ax_err.set_ylabel("mean relative t error vs double reference")
        ax_err.set_title(scene["scene"].split("/")[-1] + ": error against run time")
        ax_err.legend(fontsize=6, ncol=2)
        kinds = ["camera", "shadow", "diffuse"]
        width = 0.8 / max(1, len(scene["tracers"]))
        for i, t in enumerate(scene["tracers"]):
            vals = [t["kinds"].get(k, {}).get("mrays_median", 0) for k in kinds]
            ax_rate.bar([x + i * width for x in range(len(kinds))], vals, width, label=names[i])
        ax_rate.set_xticks([x + 0.4 - width / 2 for x in range(len(kinds))])
        ax_rate.set_xticklabels(kinds)
        ax_rate.set_ylabel("Mrays/s (median)")
        ax_rate.set_title("throughput per tracer")
        ax_rate.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print("wrote", out)


if __name__ == "__main__":
    main()
