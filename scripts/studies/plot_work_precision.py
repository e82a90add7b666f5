#!/usr/bin/python3
"""Work-precision table and plot from the runs of scripts/studies/study_work_precision.sh.

  plot_work_precision.py --out DIR     (DIR: the study's folder)

Errors are relative, volume-weighted: sqrt(sum V_i |e_i|^2 / sum V_i |u_ref,i|^2)
(on a lattice V_i = h^3, so this equals the relative plain l2 norm, paper eq. 13).
  bar:  reference = the pure-PD run of the whole bar at the same h (its own error
        is 0 by definition); coupled = the coupled PD field on its points and the
        coupled FE field (trilinear Q1 interpolation) on the reference points
        outside the PD box; pure FE = its field at all reference points.
  quad: reference = the exact solution; errors reported by the solvers.
Writes work_precision.csv, work_precision.md, work_precision.png, bar_error_vs_time.png.
"""
import argparse
import csv
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import obm_study  # noqa: E402
from obm_study import fe_at, relative_weighted_l2 as rel  # noqa: E402


def last_value(log, key):
    val = None
    with open(log) as f:
        for line in f:
            if f" {key} = " in line:
                val = float(line.split("=")[-1])
    return val


def main(out):
    rows = list(csv.DictReader(open(f"{out}/manifest.csv")))
    table = []
    for r in rows:
        c, h, m, run, wall = r["case"], float(r["h"]), r["method"], r["run"], float(r["wall_s"])
        note = ""
        if c == "bar":
            ref = obm_study.load_pd(f"{out}/bar-{r['h']}-pure_pd")
            xr, ur, vr = ref["points"], ref["displacement"], ref["volume"]
            if m == "pure_pd":
                err, note = 0.0, "reference"
            elif m == "pure_fe":
                err, note = rel(fe_at(run, "fe", xr) - ur, ur, vr), "no notch in the FE mesh"
            else:
                pd = obm_study.load_pd(run)
                key = obm_study.point_key
                at = {key(p): i for i, p in enumerate(pd["points"])}
                u = fe_at(run, "fe", xr)
                for j, p in enumerate(xr):
                    i = at.get(key(p))
                    if i is not None:
                        u[j] = pd["displacement"][i]
                if np.isnan(u).any():
                    sys.exit("work-precision: reference points covered by neither model")
                err = rel(u - ur, ur, vr)
                hist = obm_study.read_history(run)
                note = (f"{int(hist[-1]['evaluation'])} evaluations, J/J0 {min(float(x['J_over_J0']) for x in hist):.1e}; "
                        f"PD part alone {float(hist[-1]['nonlocal.error_reference_weighted_relative']):.2e}")
            table.append((c, h, m, err, wall, note))
        else:
            if m == "pure_pd":
                err = last_value(f"{run}/standalone.log", "error_weighted_relative")
            elif m == "pure_fe":
                err = last_value(f"{run}/standalone.log", "error_weighted_relative")
            else:
                hist = obm_study.read_history(run)
                last = hist[-1]
                err = float(last["nonlocal.error_weighted_relative"])
                note = (f"local side {float(last['local.error_weighted_relative']):.2e}; {len(hist)} evaluations")
            table.append((c, h, m, err, wall, note))
    with open(f"{out}/work_precision.csv", "w") as f:
        f.write("case,h,method,error_weighted_relative,wall_s,note\n")
        for t in table:
            f.write(f"{t[0]},{t[1]:.6g},{t[2]},{t[3]:.4e},{t[4]:.2f},\"{t[5]}\"\n")
    with open(f"{out}/work_precision.md", "w") as f:
        f.write("| scene | h | method | relative error (vol.-weighted) | wall s | note |\n|---|---|---|---|---|---|\n")
        for t in table:
            f.write(f"| {t[0]} | {t[1]:.4g} | {t[2]} | {t[3]:.3e} | {t[4]:.1f} | {t[5]} |\n")
    print(open(f"{out}/work_precision.md").read())

    plt = obm_study.pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for ax, c in zip(axes, ("bar", "quad")):
        for m, mark in (("coupled", "o-"), ("coupled_lsq", "D-"), ("pure_pd", "s--"), ("pure_fe", "^:")):
            pts = [(t[4], t[3], t[1]) for t in table if t[0] == c and t[2] == m and t[3] > 0]
            if pts:
                ax.loglog([p[0] for p in pts], [p[1] for p in pts], mark, label=m)
                for p in pts:
                    ax.annotate(f"h={p[2]:.3g}", (p[0], p[1]), fontsize=7)
        ax.set_title({"bar": "prenotched bar (ref: pure PD, same h)", "quad": "quadratic patch (ref: exact)"}[c])
        ax.set_xlabel("wall time [s] (whole run)")
        ax.set_ylabel("relative error, volume-weighted")
        ax.grid(True, which="both", lw=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(f"{out}/work_precision.png", dpi=110)
    bars = [r for r in rows if r["case"] == "bar" and r["method"] == "coupled"]  # the L-BFGS history
    if bars:
        finest = min(bars, key=lambda r: float(r["h"]))
        obm_study.history(finest["run"], f"{out}/bar_error_vs_time.png")
    print(f"wrote {out}/work_precision.png")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", required=False, metavar="DIR", help="the folder of study_work_precision.sh's runs")
    args = obm_study.parse_args(parser, ("out",))
    if not args.out:
        parser.error("--out DIR is required")
    main(args.out)
