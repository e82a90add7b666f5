#!/usr/bin/python3
"""Table, observed rates and a Figure-3-like PNG from study_convergence.sh's CSV.
   plot_convergence.py --out DIR     (reads DIR/convergence.csv, writes DIR/convergence.png)
Prints one line per level and the rates between levels and on average
(least squares in log-log); the volume-weighted norm is the meaningful one."""
import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import obm_study  # noqa: E402

parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
parser.add_argument("--out", metavar="DIR", help="the study's folder")
args = obm_study.parse_args(parser, ("csv", "png"))  # the old call: CSV PNG
if not args.out and not getattr(args, "csv", None):
    parser.error("--out DIR is required")
csv_file = getattr(args, "csv", None) or os.path.join(args.out, "convergence.csv")
png = getattr(args, "png", None) or os.path.join(args.out or os.path.dirname(csv_file), "convergence.png")
d = np.genfromtxt(csv_file, delimiter=",", names=True)
d = np.atleast_1d(d)
print(f"{'h':>10} {'err_n l2':>11} {'err_n vol':>11} {'err_l l2':>11} {'err_l vol':>11} {'evals':>6} {'time_s':>8}")
for r in d:
    print(f"{r['h']:10.5f} {r['nonlocal_l2']:11.4e} {r['nonlocal_weighted']:11.4e} {r['local_l2']:11.4e} "
          f"{r['local_weighted']:11.4e} {int(r['evaluations']):6d} {r['wall_time_s']:8.2f}")
rates = {}
for k in ["nonlocal_l2", "nonlocal_weighted", "local_l2", "local_weighted"]:
    if len(d) >= 2:
        step = np.diff(np.log(d[k])) / np.diff(np.log(d["h"]))
        mean = np.polyfit(np.log(d["h"]), np.log(d[k]), 1)[0]
        rates[k] = mean
        print(f"rate {k}: per level {' '.join(f'{s:.2f}' for s in step)}; <rate> = {mean:.2f}")
plt = obm_study.pyplot()
fig, axes = plt.subplots(1, 2, figsize=(10, 4.2))
for ax, side, title in [(axes[0], "nonlocal", "nonlocal (PD)"), (axes[1], "local", "local (FE)")]:
    for norm, style in [("weighted", "o-"), ("l2", "s--")]:
        k = f"{side}_{norm}"
        label = f"{'volume-weighted' if norm == 'weighted' else 'plain l2 (eq. 13)'}"
        if k in rates:
            label += f", <rate> = {rates[k]:.2f}"
        ax.loglog(d["h"], d[k], style, label=label)
    ax.set_xlabel("h")
    ax.set_ylabel("error")
    ax.set_title(title)
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=8)
fig.suptitle("coupled quadratic patch, δ fixed, h -> 0")
fig.tight_layout()
fig.savefig(png, dpi=130)
print(f"wrote {png}")
