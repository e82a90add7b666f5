#!/usr/bin/python3
"""Work-precision table and plot from the runs of scripts/study_work_precision.sh.

  plot_work_precision.py OUT

Errors are relative, volume-weighted: sqrt(sum V_i |e_i|^2 / sum V_i |u_ref,i|^2)
(on a lattice V_i = h^3, so this equals the relative plain l2 norm, paper eq. 13).
  bar:  reference = the pure-PD run of the whole bar at the same h (its own error
        is 0 by definition); coupled = the coupled PD field on its points and the
        coupled FE field (trilinear Q1 interpolation) on the reference points
        outside the PD box; pure FE = its field at all reference points.
  quad: reference = the exact solution; errors reported by the solvers.
Writes work_precision.csv, work_precision.md, work_precision.png, bar_error_vs_time.png.
"""
import csv
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import plot_scene  # noqa: E402


def p1_at(x, u, tets, points, candidates=24):
    """The P1 field of a tetrahedral mesh at points (barycentric coordinates in
    the tetrahedron that holds each point; NaN outside the mesh)."""
    from scipy.spatial import cKDTree
    corners = x[tets]                                   # (cells, 4, 3)
    tree = cKDTree(corners.mean(axis=1))
    _, near = tree.query(points, k=min(candidates, len(tets)))
    out = np.full((len(points), 3), np.nan)
    found = np.zeros(len(points), bool)
    for j in range(near.shape[1]):
        c = near[:, j]
        t = corners[c]                                  # (points, 4, 3)
        edges = np.transpose(t[:, 1:] - t[:, :1], (0, 2, 1))
        lam = np.linalg.solve(edges, (points - t[:, 0])[..., None])[..., 0]
        bary = np.column_stack([1 - lam.sum(axis=1), lam])
        hit = ~found & (bary.min(axis=1) >= -1e-9)
        out[hit] = np.einsum("pk,pkc->pc", bary[hit], u[tets[c[hit]]])
        found |= hit
    return out


def fe_at(run, prefix, points):
    """The FE field at points: P1 on tetrahedra, Q1 on a hex mesh made of
    axis-aligned boxes (structured grids)."""
    from scipy.interpolate import RegularGridInterpolator
    fe = plot_scene.load_fe(run, prefix)
    x, u = fe["x"], fe["u"]
    if fe["cells"].shape[1] == 4:
        return p1_at(x, u, fe["cells"], points)
    out = np.full((len(points), 3), np.nan)
    # the boxes of these scenes are separated along x (two halves) or one box
    parts = [x[:, 0] < 0, x[:, 0] > 0] if (x[:, 0] < 0).any() and (np.abs(x[:, 0]) > 1e-9).all() else [np.ones(len(x), bool)]
    for part in parts:
        xp, up = x[part], u[part]
        axes = [np.unique(np.round(xp[:, k], 9)) for k in range(3)]
        grid = np.zeros(tuple(len(a) for a in axes) + (3,))
        idx = [np.searchsorted(axes[k], np.round(xp[:, k], 9)) for k in range(3)]
        grid[idx[0], idx[1], idx[2]] = up
        inside = np.all([(points[:, k] >= axes[k][0] - 1e-9) & (points[:, k] <= axes[k][-1] + 1e-9) for k in range(3)], axis=0)
        f = RegularGridInterpolator(axes, grid)
        out[inside] = f(np.clip(points[inside], [a[0] for a in axes], [a[-1] for a in axes]))
    return out


def rel(e, ref, v):
    return float(np.sqrt(np.sum(v[:, None] * e**2) / np.sum(v[:, None] * ref**2)))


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
            ref = plot_scene.load_pd(f"{out}/bar-{r['h']}-pure_pd")
            xr, ur, vr = ref["points"], ref["displacement"], ref["volume"]
            if m == "pure_pd":
                err, note = 0.0, "reference"
            elif m == "pure_fe":
                err, note = rel(fe_at(run, "fe", xr) - ur, ur, vr), "no notch in the FE mesh"
            else:
                pd = plot_scene.load_pd(run)
                key = lambda p: tuple(np.round(p, 6))
                at = {key(p): i for i, p in enumerate(pd["points"])}
                u = fe_at(run, "fe", xr)
                for j, p in enumerate(xr):
                    i = at.get(key(p))
                    if i is not None:
                        u[j] = pd["displacement"][i]
                if np.isnan(u).any():
                    sys.exit("work-precision: reference points covered by neither model")
                err = rel(u - ur, ur, vr)
                hist = plot_scene.read_history(run)
                note = (f"{int(hist[-1]['evaluation'])} evaluations, J/J0 {min(float(x['J_over_J0']) for x in hist):.1e}; "
                        f"PD part alone {float(hist[-1]['nonlocal.error_reference_weighted_relative']):.2e}")
            table.append((c, h, m, err, wall, note))
        else:
            if m == "pure_pd":
                err = last_value(f"{run}/standalone.log", "error_weighted_relative")
            elif m == "pure_fe":
                err = last_value(f"{run}/standalone.log", "error_weighted_relative")
            else:
                hist = plot_scene.read_history(run)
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

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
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
        plot_scene.history(finest["run"], f"{out}/bar_error_vs_time.png")
    print(f"wrote {out}/work_precision.png")


if __name__ == "__main__":
    main(sys.argv[1])
