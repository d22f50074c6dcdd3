#!/usr/bin/env python3
"""Times two builds of the cube example against each other, interleaved.

Each round runs `cube --headless` of build A, then of build B (swapping the order every round so
neither always runs on a warm cache), and reads each method's surface-pass median from the
`timings.json` it writes. The table gives, per method, the median over rounds for each build and
the ratio B/A, with the spread (min–max) of each so run-to-run noise is visible beside the change.

    scripts/interleave-cube.py --a OLD/cube --b NEW/cube --rounds 5 --size 256x256 \
        --label-a b761430 --label-b HEAD --out docs/results/DATE-MACHINE.md
"""
import argparse
import json
import os
import platform
import statistics
import subprocess
import tempfile
from datetime import date


def run(binary, size, frames, assets):
    with tempfile.TemporaryDirectory() as out:
        cmd = [binary, "--headless", "--out", out, "--size", size, "--frames", str(frames)]
        if assets:
            cmd += ["--assets", assets]
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        with open(os.path.join(out, "timings.json")) as f:
            report = json.load(f)
    times = {m["method"]: m["surface_pass_median_ms"] for m in report["methods"]}
    return report["adapter"], times


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--a", required=True)
    p.add_argument("--b", required=True)
    p.add_argument("--label-a", default="A")
    p.add_argument("--label-b", default="B")
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--frames", type=int, default=9)
    p.add_argument("--size", default="256x256")
    p.add_argument("--assets", default=None)
    p.add_argument("--out", required=True)
    args = p.parse_args()

    runs = {"a": [], "b": []}
    adapter = None
    for r in range(args.rounds):
        order = ["a", "b"] if r % 2 == 0 else ["b", "a"]
        for which in order:
            adapter, times = run(getattr(args, which), args.size, args.frames, args.assets)
            runs[which].append(times)

    methods = list(runs["a"][0].keys())
    lines = [
        f"# Cube example, {args.label_a} against {args.label_b}, interleaved ({adapter})",
        "",
        f"- date: {date.today().isoformat()}; machine: {platform.node()} ({os.cpu_count()} cores); adapter: {adapter}",
        f"- command: `scripts/interleave-cube.py --rounds {args.rounds} --frames {args.frames} --size {args.size}`"
        f" (each round runs `cube --headless --size {args.size} --frames {args.frames}` of both builds, order alternating)",
        "- figure: the surface pass's GPU time (timestamp queries), median of the frames, then median over rounds; min–max over rounds in brackets",
        "",
        f"| method | {args.label_a} ms | {args.label_b} ms | {args.label_b} / {args.label_a} |",
        "|---|---|---|---|",
    ]
    for m in methods:
        a = [t[m] for t in runs["a"] if t.get(m) is not None]
        b = [t[m] for t in runs["b"] if t.get(m) is not None]
        if not a or not b:
            lines.append(f"| {m} | not timed | not timed | |")
            continue
        ma, mb = statistics.median(a), statistics.median(b)
        lines.append(
            f"| {m} | {ma:.3f} ({min(a):.3f}–{max(a):.3f}) | {mb:.3f} ({min(b):.3f}–{max(b):.3f}) | {mb / ma:.3f} |"
        )
    with open(args.out, "w") as f:
        f.write("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
