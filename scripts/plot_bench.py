#!/usr/bin/python3
"""Plots a `clrt bench --json` file: per scene, Mrays/s per ray kind and tracer, and error
against rate (one point per tracer and ray kind, exact answers on a floor labelled 0); for a `clrt bench --quality ...` file, build time against
camera Mrays/s per build quality and scene, Embree medium and high beside them. Uses
Debian's python3-matplotlib (hence /usr/bin/python3).
Usage: scripts/plot_bench.py bench.json out.png"""
import json
import os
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


def plot_tracers(data, out):
    """One row per scene: Mrays/s per ray kind and tracer (left), and each tracer's error
    against its rate (right): the mean relative t error of closest hits, the fraction of
    flipped occlusion answers of shadow rays. One legend for the whole figure: a colour per
    tracer (labels as in the README table), a marker per ray kind; exact answers (error 0) sit
    on a floor labelled 0."""
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from bench_table import label
    scenes = data["scenes"]
    kinds = ["camera", "shadow", "diffuse"]
    markers = {"camera": "o", "shadow": "s", "diffuse": "^"}
    order = []  # tracer labels in first-seen order, one colour each across the panels
    for scene in scenes:
        for t in scene["tracers"]:
            if not t["name"].startswith("host double") and label(t["name"]) not in order:
                order.append(label(t["name"]))
    colours = {name: plt.cm.tab10(i % 10) for i, name in enumerate(order)}
    floor = 1e-9
    fig, axes = plt.subplots(len(scenes), 2, figsize=(13, 3.4 * len(scenes) + 1.2), squeeze=False)
    for row, scene in enumerate(scenes):
        ax_rate, ax_err = axes[row]
        tracers = [t for t in scene["tracers"] if not t["name"].startswith("host double")]
        width = 0.84 / max(1, len(tracers))
        title = scene["scene"].split("/")[-1]
        for i, t in enumerate(tracers):
            name = label(t["name"])
            vals = [t["kinds"].get(k, {}).get("mrays_median", 0) for k in kinds]
            ax_rate.bar([x + i * width for x in range(len(kinds))], vals, width, color=colours[name])
            for kind in kinds:
                k = t["kinds"].get(kind)
                if not k:
                    continue
                err = k["error"]["occlusion_flips" if kind == "shadow" else "mean_rel_t_error"]
                ax_err.scatter(k["mrays_median"], max(err, floor), marker=markers[kind], color=colours[name], s=30)
        ax_rate.set_xticks([x + 0.42 - width / 2 for x in range(len(kinds))])
        ax_rate.set_xticklabels(kinds)
        ax_rate.set_ylabel("Mrays/s (median)")
        ax_rate.set_title(f"{title}: rate per ray kind")
        ax_err.set_xscale("log")
        ax_err.set_yscale("log")
        ax_err.set_ylim(floor / 3, 1e-4)
        ticks = [floor, 1e-8, 1e-7, 1e-6, 1e-5]
        ax_err.set_yticks(ticks)
        ax_err.set_yticklabels(["0 (exact)", "1e-8", "1e-7", "1e-6", "1e-5"])
        ax_err.set_xlabel("Mrays/s (median)")
        ax_err.set_ylabel("error: mean relative t error;\nshadow rays: occlusion flips")
        ax_err.set_title(f"{title}: error against rate (right and low is better)")
    handles = [plt.Rectangle((0, 0), 1, 1, color=colours[n]) for n in order]
    handles += [plt.Line2D([], [], marker=markers[k], color="grey", linestyle="") for k in kinds]
    fig.legend(handles, order + [k + " rays" for k in kinds], loc="upper center", ncol=5, fontsize=8,
               frameon=False)
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.9 / (3.4 * len(scenes) + 1.2)))
    fig.savefig(out, dpi=100)
    print("wrote", out)


def main():
    data = json.load(open(sys.argv[1]))
    out = sys.argv[2]
    if "quality" in data:
        plot_quality(data, out)
        return
    plot_tracers(data, out)


if __name__ == "__main__":
    main()
