#!/usr/bin/python3
"""Table of scripts/study_long_bar.sh: long_bar_table.py OUT LEVELS.

Errors are relative l2 over PD points (equal volumes on a lattice), split
into near the notch (|x| < 2, PD only) and the overlap (2 < |x| < 5):
  coupled   the coupled PD field against the pure-PD run of the whole bar on
            the same lattice (points matched by coordinates);
  own       the two models' own difference without the notch: pure FE of the
            whole bar (Q1, interpolated) against pure PD of the whole bar;
  pure FE   pure FE (no notch) against pure PD with the notch.
"""
import csv
import os
import subprocess
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import plot_scene  # noqa: E402
from plot_work_precision import fe_at  # noqa: E402


def matched(run, ref):
    """The run's PD field and the reference's at the run's points."""
    a, b = plot_scene.load_pd(run), plot_scene.load_pd(ref)
    index = {tuple(np.round(p, 6)): i for i, p in enumerate(b["points"])}
    rows = [index[tuple(np.round(p, 6))] for p in a["points"]]
    return a["points"], a["displacement"], b["displacement"][rows]


def split(points, u, ref):
    ax = np.abs(points[:, 0])
    out = []
    for mask in (ax < 2, (ax > 2) & (ax < 5)):
        out.append(float(np.linalg.norm(u[mask] - ref[mask]) / np.linalg.norm(ref[mask])))
    return out


def main(out, levels):
    runs = {(r["level"], r["case"]): r for r in csv.DictReader(open(f"{out}/runs.csv"))}
    table = []
    for level in range(1, levels + 1):
        L = str(level)
        h = float(runs[(L, "coupled")]["h"])
        pts, uc, uref = matched(f"{out}/coupled-{L}", f"{out}/pure_pd-{L}")
        coupled = split(pts, uc, uref)
        ref_nn = plot_scene.load_pd(f"{out}/pure_pd_nonotch-{L}")
        near5 = np.abs(ref_nn["points"][:, 0]) < 5
        ufe = fe_at(f"{out}/pure_fe-{L}", "fe", ref_nn["points"][near5])
        own = split(ref_nn["points"][near5], ufe, ref_nn["displacement"][near5])
        ref = plot_scene.load_pd(f"{out}/pure_pd-{L}")
        near5n = np.abs(ref["points"][:, 0]) < 5
        pure_fe = split(ref["points"][near5n], fe_at(f"{out}/pure_fe-{L}", "fe", ref["points"][near5n]),
                        ref["displacement"][near5n])
        wall_pd = float(runs[(L, "pure_pd")]["wall_s"])
        wall_c = float(runs[(L, "coupled")]["wall_s"])
        table.append({
            "h": f"{h:.4g}", "PD points (whole)": len(ref["points"]), "PD points (coupled)": len(pts),
            "pure PD wall s": f"{wall_pd:.1f}", "pure PD peak MiB": f"{int(runs[(L, 'pure_pd')]['peak_rss_kib']) / 1024:.0f}",
            "coupled wall s": f"{wall_c:.1f}", "coupled peak MiB (largest process)": f"{int(runs[(L, 'coupled')]['peak_rss_kib']) / 1024:.0f}",
            "pure PD / coupled": f"{wall_pd / wall_c:.2f}",
            "forward solves": runs[(L, "coupled")]["forward_solves"],
            "coupled error near": f"{coupled[0]:.4f}", "coupled error overlap": f"{coupled[1]:.4f}",
            "own difference near": f"{own[0]:.4f}", "own difference overlap": f"{own[1]:.4f}",
            "pure FE error near": f"{pure_fe[0]:.4f}", "pure FE error overlap": f"{pure_fe[1]:.4f}",
            "pure FE wall s": f"{float(runs[(L, 'pure_fe')]['wall_s']):.1f}",
        })
    with open(f"{out}/long_bar.csv", "w") as f:
        w = csv.DictWriter(f, fieldnames=list(table[0])); w.writeheader(); w.writerows(table)
    load = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    with open(f"{out}/long_bar.md", "w") as f:
        f.write(f"Long prenotched bar (configs/long_bar.toml), δ = 3h; load at the end: {load}\n\n")
        f.write("| " + " | ".join(table[0]) + " |\n|" + "---|" * len(table[0]) + "\n")
        for t in table:
            f.write("| " + " | ".join(str(v) for v in t.values()) + " |\n")
    print(open(f"{out}/long_bar.md").read())


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]))
