#!/usr/bin/python3
"""Table of scripts/studies/study_long_bar.sh: long_bar_table.py --out DIR --levels N.

Errors are relative l2 over PD points (equal volumes on a lattice), split
into near the notch (|x| < 2, PD only) and the overlap (2 < |x| < 5):
  coupled   the coupled PD field against the pure-PD run of the whole bar on
            the same lattice (points matched by coordinates);
  own       the two models' own difference without the notch: pure FE of the
            whole bar (Q1, interpolated) against pure PD of the whole bar;
  pure FE   pure FE (no notch) against pure PD with the notch.
Every run is also judged against the finest level's pure PD (its lattice
field interpolated trilinearly at the run's points; the notch plane x = 0 lies
between lattice planes at every level, so no interpolation crosses it), and
long_bar.png plots that error against wall time.
"""
import argparse
import csv
import os
import subprocess
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import obm_study  # noqa: E402
from obm_study import fe_at  # noqa: E402


matched = obm_study.matched_pd


def split(points, u, ref):
    ax = np.abs(points[:, 0])
    out = []
    for mask in (ax < 2, (ax > 2) & (ax < 5)):
        out.append(obm_study.relative_l2(u[mask], ref[mask]))
    return out


def finest_at(finest):
    """The finest pure-PD field as a function of points (trilinear on its lattice)."""
    from scipy.interpolate import RegularGridInterpolator
    x, u = finest["points"], finest["displacement"]
    axes = [np.unique(np.round(x[:, k], 9)) for k in range(3)]
    grid = np.full(tuple(len(a) for a in axes) + (3,), np.nan)
    idx = tuple(np.searchsorted(axes[k], np.round(x[:, k], 9)) for k in range(3))
    grid[idx] = u
    if np.isnan(grid).any():
        raise SystemExit("the finest pure-PD run is not a full lattice")
    # Points of coarser lattices lie inside the finest one's hull; fill_value=None
    # lets the ones that round-off puts 1e-10 outside through.
    f = RegularGridInterpolator(axes, grid, bounds_error=False, fill_value=None)
    return lambda points: f(points)


def adjoint_solves(run):
    rows = list(csv.DictReader(open(f"{run}/history.csv")))
    return rows[-1]["adjoint_solves"] if rows else ""


def plot(out, table):
    plt = obm_study.pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for ax, where in zip(axes, ("near", "overlap")):
        for case, marker in (("pure PD", "o"), ("coupled", "s"), ("pure FE", "^")):
            # The finest pure PD is the reference itself (error 0): not on a log axis.
            kept = [r for r in table if float(r[f"{case} vs finest {where}"]) > 0]
            t = [float(r[f"{case} wall s"]) for r in kept]
            e = [100 * float(r[f"{case} vs finest {where}"]) for r in kept]
            ax.loglog(t, e, marker=marker, label=case)
            for r, ti, ei in zip(kept, t, e):
                ax.annotate(f"h={r['h']}", (ti, ei), fontsize=7, xytext=(3, 3), textcoords="offset points")
        ax.set_xlabel("wall time of the whole run (s)")
        ax.set_title("near the notch (|x| < 2)" if where == "near" else "overlap (2 < |x| < 5)")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel(f"error against the pure PD at h = {table[-1]['h']} (%)")
    axes[0].legend()
    fig.suptitle("Long prenotched bar: work–precision")
    fig.tight_layout()
    fig.savefig(f"{out}/long_bar.png", dpi=120)


def main(out, levels):
    runs = {(r["level"], r["case"]): r for r in csv.DictReader(open(f"{out}/runs.csv"))}
    finest = finest_at(obm_study.load_pd(f"{out}/pure_pd-{levels}"))

    def vs_finest(points, u):
        return split(points, u, finest(points))

    table = []
    for level in range(1, levels + 1):
        L = str(level)
        h = float(runs[(L, "coupled")]["h"])
        pts, uc, uref = matched(f"{out}/coupled-{L}", f"{out}/pure_pd-{L}")
        coupled = split(pts, uc, uref)
        ref_nn = obm_study.load_pd(f"{out}/pure_pd_nonotch-{L}")
        near5 = np.abs(ref_nn["points"][:, 0]) < 5
        ufe = fe_at(f"{out}/pure_fe-{L}", "fe", ref_nn["points"][near5])
        own = split(ref_nn["points"][near5], ufe, ref_nn["displacement"][near5])
        ref = obm_study.load_pd(f"{out}/pure_pd-{L}")
        near5n = np.abs(ref["points"][:, 0]) < 5
        pure_fe = split(ref["points"][near5n], fe_at(f"{out}/pure_fe-{L}", "fe", ref["points"][near5n]),
                        ref["displacement"][near5n])
        coupled_f = vs_finest(pts, uc)
        pure_pd_f = vs_finest(ref["points"][near5n], ref["displacement"][near5n])
        pure_fe_f = vs_finest(ref["points"][near5n], fe_at(f"{out}/pure_fe-{L}", "fe", ref["points"][near5n]))
        wall_pd = float(runs[(L, "pure_pd")]["wall_s"])
        wall_c = float(runs[(L, "coupled")]["wall_s"])
        table.append({
            "h": f"{h:.4g}", "PD points (whole)": len(ref["points"]), "PD points (coupled)": len(pts),
            "pure PD wall s": f"{wall_pd:.1f}", "pure PD peak MiB": f"{int(runs[(L, 'pure_pd')]['peak_rss_kib']) / 1024:.0f}",
            "coupled wall s": f"{wall_c:.1f}", "coupled peak MiB (largest process)": f"{int(runs[(L, 'coupled')]['peak_rss_kib']) / 1024:.0f}",
            "pure PD / coupled": f"{wall_pd / wall_c:.2f}",
            "forward solves": runs[(L, "coupled")]["forward_solves"],
            "adjoint solves": adjoint_solves(f"{out}/coupled-{L}"),
            "coupled error near": f"{coupled[0]:.4f}", "coupled error overlap": f"{coupled[1]:.4f}",
            "own difference near": f"{own[0]:.4f}", "own difference overlap": f"{own[1]:.4f}",
            "pure FE error near": f"{pure_fe[0]:.4f}", "pure FE error overlap": f"{pure_fe[1]:.4f}",
            "pure FE wall s": f"{float(runs[(L, 'pure_fe')]['wall_s']):.1f}",
            "pure FE peak MiB": f"{int(runs[(L, 'pure_fe')]['peak_rss_kib']) / 1024:.0f}",
            "coupled vs finest near": f"{coupled_f[0]:.4f}", "coupled vs finest overlap": f"{coupled_f[1]:.4f}",
            "pure PD vs finest near": f"{pure_pd_f[0]:.4f}", "pure PD vs finest overlap": f"{pure_pd_f[1]:.4f}",
            "pure FE vs finest near": f"{pure_fe_f[0]:.4f}", "pure FE vs finest overlap": f"{pure_fe_f[1]:.4f}",
        })
    with open(f"{out}/long_bar.csv", "w") as f:
        w = csv.DictWriter(f, fieldnames=list(table[0])); w.writeheader(); w.writerows(table)
    load = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    with open(f"{out}/long_bar.md", "w") as f:
        f.write(f"Long prenotched bar (configs/long_bar.toml), δ = 3h; load at the end: {load}\n\n")
        f.write("| " + " | ".join(table[0]) + " |\n|" + "---|" * len(table[0]) + "\n")
        for t in table:
            f.write("| " + " | ".join(str(v) for v in t.values()) + " |\n")
    plot(out, table)
    print(open(f"{out}/long_bar.md").read())


if __name__ == "__main__":
    # Alike in shape with stability_table.py's command line (argparse, --out
    # and one required list); the flags and their meaning are each table's own.
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", metavar="DIR", help="the folder of study_long_bar.sh's runs")
    parser.add_argument("--levels", metavar="N", help="how many levels it ran (the finest is the reference)")
    args = obm_study.parse_args(parser, ("out", "levels"))
    if not args.out or not args.levels:
        parser.error("--out DIR and --levels N are required")
    main(args.out, int(args.levels))
