#!/usr/bin/env python3
"""How the repair's interval confidence ranks its intervals (docs/repair.md, "Evidence and confidence").

Corrupts a clean take with `kinrepair corrupt` for each seed, repairs it with `kinrepair repair --json`,
and for every interval of the repair takes the mean distance of its samples to the clean take and whether
it overlaps a corrupted sample (was needed). Prints one Markdown row per confidence band.

    scripts/confidence-check.py build/kinrepair CLEAN.c3d SUBJECT.json SEEDS [--patterns DATA] [CLEAN2 SUBJECT2 SEEDS2 ...]

SEEDS as 1-2 or 1,3. Only the standard library; kinrepair converts the takes to TRC for reading.
"""
import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path


def read_trc(path):
    lines = Path(path).read_text().split("\n")
    labels = [h for h in lines[3].split("\t")[2:] if h]
    frames = []
    for line in lines[5:]:
        if not line.strip():
            continue
        cells = line.split("\t")[2:]
        row = []
        for k in range(len(labels)):
            try:
                row.append(tuple(float(cells[3 * k + i]) for i in range(3)))
            except (ValueError, IndexError):
                row.append(None)
        frames.append(row)
    return labels, frames


def seeds_of(text):
    out = []
    for part in text.split(","):
        if "-" in part:
            a, b = part.split("-")
            out.extend(range(int(a), int(b) + 1))
        else:
            out.append(int(part))
    return out


def main(argv):
    if len(argv) < 5:
        print(__doc__, file=sys.stderr)
        return 2
    kinrepair = argv[1]
    rest = argv[2:]
    patterns = []
    if "--patterns" in rest:
        i = rest.index("--patterns")
        patterns = ["--patterns", rest[i + 1]]
        rest = rest[:i] + rest[i + 2:]
    rows = []  # (confidence, mean error mm, needed)
    with tempfile.TemporaryDirectory() as tmp:
        t = Path(tmp)
        for clean, subject, seeds in zip(rest[0::3], rest[1::3], rest[2::3]):
            subprocess.run([kinrepair, "convert", clean, str(t / "clean.trc"), "-q"], check=True)
            labels, truth_frames = read_trc(t / "clean.trc")
            for seed in seeds_of(seeds):
                broken, truth = t / "broken.c3d", t / "truth.json"
                subprocess.run([kinrepair, "corrupt", clean, "-o", str(broken), "--truth", str(truth), "--seed",
                                str(seed), "-q"] + patterns, check=True, stdout=subprocess.DEVNULL)
                subprocess.run([kinrepair, "repair", str(broken), "--subject", subject, "-o", str(t / "out.c3d"),
                                "--json", str(t / "out.json"), "-q"], check=True, stdout=subprocess.DEVNULL)
                subprocess.run([kinrepair, "convert", str(t / "out.c3d"), str(t / "out.trc"), "-q"], check=True)
                out_labels, out_frames = read_trc(t / "out.trc")
                corrupted = set()
                for iv in json.loads(truth.read_text())["intervals"]:
                    for f in range(iv["first"], iv["last"] + 1):
                        corrupted.add((f, iv["label"]))
                for iv in json.loads((t / "out.json").read_text())["intervals"]:
                    k, kt = out_labels.index(iv["marker"]), labels.index(iv["marker"])
                    errors = []
                    for f in range(iv["first"], iv["last"] + 1):
                        a, b = out_frames[f][k], truth_frames[f][kt]
                        if a is not None and b is not None:
                            errors.append(math.dist(a, b))
                    if errors:
                        needed = any((f, iv["marker"]) in corrupted for f in range(iv["first"], iv["last"] + 1))
                        rows.append((iv["confidence"], sum(errors) / len(errors), needed))
    print("| confidence | intervals | needed (overlap a corruption) | mean error of their samples (mm) |")
    print("|---|---:|---:|---:|")
    for lo, hi in [(0, 0.5), (0.5, 0.7), (0.7, 0.85), (0.85, 0.95), (0.95, 1.01)]:
        band = [r for r in rows if lo <= r[0] < hi]
        if band:
            print(f"| {lo:.2f}–{min(hi, 1.0):.2f} | {len(band)} | {100 * sum(r[2] for r in band) / len(band):.0f} % "
                  f"| {sum(r[1] for r in band) / len(band):.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
