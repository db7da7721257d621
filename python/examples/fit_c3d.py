"""A patient measured in the gait lab, fitted to the shipped clinic's device.

Reads a real Vicon trial (Plug-in Gait angles and joint centres), averages its left strides,
takes the thigh and shank from the joint centres, fits that patient to the one-frame device
of results/clinic-1500-1900 walking the trial's own gait, and plots the device's ankle path
against the patient's.

    python python/examples/fit_c3d.py [--out fit_c3d.png]

Run from the repository root after `pip install ./python`. Headless (matplotlib's Agg).
"""

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import exosynth  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
parser = argparse.ArgumentParser()
parser.add_argument("--trial", default=str(ROOT / "tests/data/c3d/PiG_Motion-FlatFoot-Full.c3d"))
parser.add_argument("--side", default="left")
parser.add_argument("--device", default=str(ROOT / "results/clinic-1500-1900"))
parser.add_argument("--out", default="fit_c3d.png")
args = parser.parse_args()

lab = exosynth.gait.import_lab(args.trial, side=args.side)
print(f"{Path(args.trial).name}: {lab['strides']} strides of {lab['median_stride_s']:.2f} s, "
      f"thigh {lab['thigh_mm']:.1f} mm, shank {lab['shank_mm']:.1f} mm")

device = exosynth.load_device(args.device)
fit = device.fit(thigh_mm=lab["thigh_mm"], shank_mm=lab["shank_mm"],
                 gait=[args.trial], side=args.side)
m = fit["metrics"]
print(f"{device.name}: path RMS {m['path_rms_mm']:.1f} mm, constraint shortfall "
      f"{fit['violation']:.3f}, settings {fit['offsets_mm']} mm")

fig, ax = plt.subplots(figsize=(8, 4.5))
ax.plot(fit["target_ankle"][:, 0], fit["target_ankle"][:, 1], "k.-", label="the patient's ankle")
ax.plot(fit["path"][:, 0], fit["path"][:, 1], "C1-", label=f"M on {device.name}, as set")
ax.plot(fit["ankle"][:, 0], fit["ankle"][:, 1], "C1o", ms=3, label="M at the gait samples")
ax.set_xlabel("forward (mm)")
ax.set_ylabel("up (mm)")
ax.set_aspect("equal")
ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.3), ncol=3, frameon=False)
ax.set_title(f"{Path(args.trial).name}, {args.side}: fitted path RMS {m['path_rms_mm']:.1f} mm")
fig.tight_layout()
fig.savefig(args.out, dpi=100)
print(f"plot: {args.out}")
