#!/usr/bin/env python3
"""Checks the Kubernetes recipe of a split render: RENDER is one Indexed Job whose pods pick
their task by JOB_COMPLETION_INDEX and whose completions equal what TASK_SCRIPT count makes of
its env; STITCH is a Job with the same split settings. One line per problem, exit 1.
Usage: check_k8s_job.py RENDER.yaml STITCH.yaml TASK_SCRIPT"""
import os
import subprocess
import sys

import yaml

SPLIT_KEYS = ("SCENE", "OUT_DIR", "FRAMES", "TILES", "WIDTH", "HEIGHT")


def load_job(path):
    with open(path) as f:
        docs = [d for d in yaml.safe_load_all(f) if d is not None]
    if len(docs) != 1:
        sys.exit(f"{path}: {len(docs)} documents, expected one Job")
    job = docs[0]
    if job.get("apiVersion") != "batch/v1" or job.get("kind") != "Job":
        sys.exit(f"{path}: apiVersion/kind is {job.get('apiVersion')}/{job.get('kind')}, expected batch/v1 Job")
    try:
        pod = job["spec"]["template"]["spec"]
        container = pod["containers"][0]
        env = {e["name"]: str(e["value"]) for e in container.get("env", [])}
    except (KeyError, IndexError, TypeError) as e:
        sys.exit(f"{path}: no spec.template.spec.containers[0] with env name/value pairs ({e!r})")
    if pod.get("restartPolicy") not in ("Never", "OnFailure"):
        sys.exit(f"{path}: spec.template.spec.restartPolicy must be Never or OnFailure for a Job")
    return job, container, env


def main():
    render_path, stitch_path, task_script = sys.argv[1:4]
    job, container, env = load_job(render_path)
    spec = job["spec"]
    if spec.get("completionMode") != "Indexed":
        sys.exit(f"{render_path}: spec.completionMode is {spec.get('completionMode')!r}, expected Indexed")
    completions, parallelism = spec.get("completions"), spec.get("parallelism")
    if not isinstance(completions, int) or completions < 1:
        sys.exit(f"{render_path}: spec.completions {completions!r} is not a positive integer")
    if not isinstance(parallelism, int) or not 1 <= parallelism <= completions:
        sys.exit(f"{render_path}: spec.parallelism {parallelism!r} is not an integer in 1..completions")
    if "JOB_COMPLETION_INDEX" not in " ".join(container.get("command", []) + container.get("args", [])):
        sys.exit(f"{render_path}: the container's command does not pass JOB_COMPLETION_INDEX")
    for key in SPLIT_KEYS:
        if key not in env:
            sys.exit(f"{render_path}: the container's env lacks {key}")
    count = subprocess.run([task_script, "count"], env={**os.environ, **env}, capture_output=True, text=True)
    if count.returncode != 0 or count.stdout.strip() != str(completions):
        sys.exit(f"{render_path}: spec.completions is {completions}, but {task_script} count gives "
                 f"{count.stdout.strip() or count.stderr.strip()} for its env")
    _, stitch_container, stitch_env = load_job(stitch_path)
    if stitch_container.get("command", [])[-1:] != ["stitch"]:
        sys.exit(f"{stitch_path}: the container's command does not end in 'stitch'")
    for key in SPLIT_KEYS:
        if stitch_env.get(key) != env[key]:
            sys.exit(f"{stitch_path}: env {key} is {stitch_env.get(key)!r}, but {render_path} has {env[key]!r}")
    print(f"{render_path}: Indexed Job of {completions} completions, {parallelism} in parallel; {stitch_path} matches")


if __name__ == "__main__":
    main()
