#!/usr/bin/env python3
"""Makes docs/images/python-trajectory.png, the picture of docs/python.md: CMU 01_01 repaired with the
cmu41 template from Python, and the marker with the longest repaired interval before and after.

    PYTHONPATH=build/python python3 scripts/python_plot.py [DATA_DIR] [OUT.png]

DATA_DIR defaults to ../shared/data beside the checkout. Needs python3-matplotlib.
"""
import pathlib
import sys

import matplotlib

matplotlib.use("Agg")  # no display needed
import matplotlib.pyplot as plt
import numpy as np

import kinrepair

root = pathlib.Path(__file__).resolve().parents[1]
data = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else root / ".." / "shared" / "data"
out = pathlib.Path(sys.argv[2]) if len(sys.argv) > 2 else root / "docs" / "images" / "python-trajectory.png"

take = kinrepair.read(data / "takes" / "cmu-01_01" / "01_01.c3d")
repaired, report = kinrepair.repair(take, template="cmu41")

# The marker whose longest interval is longest; its frames around that interval.
longest = max(report["intervals"], key=lambda i: i["last"] - i["first"])
m = take.labels.index(longest["marker"])
first, last = longest["first"], longest["last"]
pad = max(60, last - first)
frames = np.arange(max(0, first - pad), min(take.num_frames, last + pad + 1))
t = (frames + take.first_frame - 1) / take.rate

before = np.where(take.valid[frames, m, None], take.positions[frames, m], np.nan)
after = repaired.positions[frames, m]
fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 6))
for k, (ax, axis) in enumerate(zip(axes, "xyz")):
    ax.plot(t, 100 * after[:, k], color="tab:orange", lw=2, label="repaired")
    ax.plot(t, 100 * before[:, k], color="tab:blue", lw=1.2, label="as captured")
    ax.axvspan((first + take.first_frame - 1) / take.rate, (last + take.first_frame - 1) / take.rate,
               color="0.9", zorder=0)
    ax.set_ylabel(f"{axis} (cm)")
axes[0].legend(loc="upper right", fontsize=8)
axes[0].set_title(f"CMU 01_01, marker {longest['marker']}: a {longest['reason']} interval of "
                  f"{last - first + 1} frames (grey)\nbefore and after kinrepair.repair(take, template='cmu41')",
                  fontsize=10)
axes[-1].set_xlabel("time (s)")
fig.tight_layout()
out.parent.mkdir(parents=True, exist_ok=True)
fig.savefig(out, dpi=90)
print(f"wrote {out}")
