#!/usr/bin/python3
"""What the studies and the launcher share: where the repository and the
build are, reading run folders (history.csv, the HDF5 fields), the norms the
studies report, the FE field at arbitrary points, the common matplotlib
set-up and the two standard plots of a run (deformed shape, history).
Imported by the scripts in scripts/studies/ and by scripts/run_outputs.py;
not a command.

The build is OBM_BUILD_DIR when it is set, else <root>/build (the same rule
as scripts/studies/common.sh, scripts/build.sh and scripts/obm).
"""
import argparse
import csv
import os
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def build_dir():
    """The build tree: $OBM_BUILD_DIR, else <root>/build."""
    return os.environ.get("OBM_BUILD_DIR") or os.path.join(ROOT, "build")


def program(name):
    """A program of the build tree, e.g. program("fe_solver") -> <build>/fe_solver/fe_solver."""
    return os.path.join(build_dir(), name, name)


def pyplot():
    """matplotlib.pyplot without a display (every study writes PNG files)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def parse_args(parser, old_positional=("out",), argv=None):
    """The studies' one argument style: flags (--out DIR, ...). Positional
    arguments of the old calls are still accepted and fill the flags named in
    old_positional in order (a trailing "name*" takes the rest, joined by
    commas), each with a deprecation line on stderr."""
    parser.add_argument("old_positional", nargs="*", help=argparse.SUPPRESS)
    args = parser.parse_intermixed_args(argv)
    given = args.old_positional
    del args.old_positional
    names = list(old_positional)
    if names and names[-1].endswith("*") and len(given) >= len(names):
        given = given[:len(names) - 1] + [",".join(given[len(names) - 1:])]
    if len(given) > len(names):
        parser.error(f"unexpected argument {given[len(names)]}")
    for name, value in zip(names, given):
        name = name.rstrip("*")
        if getattr(args, name, None) not in (None, parser.get_default(name)):
            parser.error(f"--{name.replace('_', '-')} given twice (as a flag and as a positional argument)")
        print(f"{parser.prog}: deprecated: the positional {name.upper()}; use --{name.replace('_', '-')} {value}",
              file=sys.stderr)
        setattr(args, name, value)
    return args


# Norms -----------------------------------------------------------------------

def relative_l2(u, ref):
    """||u - ref|| / ||ref|| (plain l2 over all points and components, paper eq. 13)."""
    return float(np.linalg.norm(u - ref) / np.linalg.norm(ref))


def relative_weighted_l2(e, ref, volumes):
    """sqrt(sum V_i |e_i|^2 / sum V_i |ref_i|^2), e the error field (volume-weighted;
    on a lattice V_i = h^3 and this equals the plain relative l2 norm)."""
    v = np.asarray(volumes)[:, None]
    return float(np.sqrt(np.sum(v * e**2) / np.sum(v * ref**2)))


def point_key(p, digits=6):
    """A point as a dictionary key: its coordinates rounded (matching points of two runs)."""
    return tuple(np.round(p, digits))


def matched_pd(run, ref):
    """The run's PD points and displacements, and the reference run's displacements
    at the same points (matched by coordinates; every point must exist in ref)."""
    a, b = load_pd(run), load_pd(ref)
    index = {point_key(p): i for i, p in enumerate(b["points"])}
    rows = [index[point_key(p)] for p in a["points"]]
    return a["points"], a["displacement"], b["displacement"][rows]


# Run folders -----------------------------------------------------------------

def read_history(run):
    with open(f"{run}/history.csv") as f:
        rows = list(csv.DictReader(f))
    return rows


def load_pd(run):
    import h5py
    with h5py.File(f"{run}/pd_solution.h5", "r") as h:
        fields = {k: h["fields"][k][()] for k in h["fields"].keys()}
        return {"points": h["mesh/coordinates"][()], **fields}


def load_fe(run, prefix="fe"):
    import h5py
    with h5py.File(f"{run}/{prefix}_solution.h5", "r") as h:
        return {"x": h["mesh/coordinates"][()], "u": h["fields/displacement"][()],
                "cells": h["mesh/topology"][()]}


# Fields a run can hold, each a set of points and their displacements.
FIELD_FILES = (("pd_solution.h5", "PD points"), ("fe_solution.h5", "FE nodes"),
               ("fe_nonlocal_solution.h5", "FE nodes (nonlocal side)"))
MAX_PLOTTED_POINTS = 60000  # beyond, every k-th point: a scatter of millions takes minutes


def fields(run):
    """[(label, points, displacements)] of the field files the run wrote."""
    found = []
    for name, label in FIELD_FILES:
        if not os.path.exists(f"{run}/{name}"):
            continue
        if name == "pd_solution.h5":
            pd = load_pd(run)
            found.append((label, pd["points"], pd["displacement"]))
        else:
            fe = load_fe(run, name[:-len("_solution.h5")])
            found.append((label, fe["x"], fe["u"]))
    return found


def magnification(found):
    """A round factor that makes the largest displacement a tenth of the body's size."""
    x = np.vstack([p for _, p, _ in found])
    size = (x.max(axis=0) - x.min(axis=0)).max()
    umax = max(np.abs(u).max() for _, _, u in found)
    if umax == 0 or size == 0:
        return 1.0
    raw = 0.1 * size / umax
    return float(f"{raw:.1g}")


def ordinal(n):
    """1st, 2nd, 3rd, 4th, ..., 11th, 12th, 13th, 21st, ..."""
    suffix = "th" if 10 <= n % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(n % 10, "th")
    return f"{n}{suffix}"


def deformed(run, png, scale=None):
    plt = pyplot()
    from matplotlib.colors import Normalize
    found = fields(run)
    if not found:
        raise OSError(f"{run}: no pd_solution.h5, fe_solution.h5 or fe_nonlocal_solution.h5")
    if scale is None:
        scale = magnification(found)
    thinned = ""
    shown = []  # (label, deformed positions, |u|)
    for label, x, u in found:
        step = max(1, len(x) // MAX_PLOTTED_POINTS)
        if step > 1:
            thinned = f", every {ordinal(step)} point"
        x, u = x[::step], u[::step]
        shown.append((label, x + scale * u, np.linalg.norm(u, axis=1)))
    # One colour scale for both models: the same |u| is the same colour
    # whichever model carries it.
    norm = Normalize(vmin=min(m.min() for _, _, m in shown), vmax=max(m.max() for _, _, m in shown))
    # The canvas fitted to the body's XY extent (a square body, a square plot).
    every = np.vstack([y for _, y, _ in shown])
    width, height = np.ptp(every[:, 0]), np.ptp(every[:, 1])
    aspect = height / width if width > 0 and height > 0 else 1.0
    fig_width = 11.0 if aspect < 1 else max(5.0, 11.0 / aspect)
    fig, ax = plt.subplots(figsize=(fig_width, min(9.0, max(3.0, fig_width * aspect * 0.9 + 1.2))))
    sc = None
    for label, y, mag in shown:
        if label == "PD points":
            s = ax.scatter(y[:, 0], y[:, 1], c=mag, norm=norm, s=4, cmap="viridis", edgecolors="k",
                           linewidths=0.1, label=label)
        else:
            s = ax.scatter(y[:, 0], y[:, 1], c=mag, norm=norm, s=2, marker="s", cmap="viridis", label=label)
        sc = sc or s
    fig.colorbar(sc, ax=ax, label="|u| (both models)")
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_title(f"{run.rstrip('/').split('/')[-1]}: deformed shape, displacements x {scale:g} "
                 f"(XY projection{thinned})")
    ax.legend(loc="upper right", markerscale=3)
    fig.tight_layout()
    fig.savefig(png, dpi=130)
    plt.close(fig)
    print(f"wrote {png}")


def is_error_column(name):
    return name.endswith("error_weighted_relative") or name.endswith("relative_error_weighted") or \
        name.endswith("error_reference_weighted_relative")


def history(run, png):
    plt = pyplot()
    rows = read_history(run)
    if not rows:
        raise ValueError(f"{run}/history.csv has no rows")
    t = np.array([float(r["wall_time_s"]) for r in rows])
    fig, ax = plt.subplots(figsize=(7, 4.5))
    # The errors are NaN where an iterate was not solved (diagnose_every):
    # each series is drawn through its computed values only.
    for k, style in [("J_over_J0", "k.-")] + [(k, ".-") for k in rows[0].keys() if is_error_column(k)]:
        v = np.array([float(r[k]) for r in rows])
        keep = np.isfinite(v) & (v > 0) & (t > 0)
        if keep.any():
            ax.loglog(t[keep], v[keep], style, lw=0.8, ms=3, label="J/J0" if k == "J_over_J0" else k)
    ax.set_xlabel("wall time [s]")
    ax.set_ylabel("relative error (volume-weighted) / J/J0")
    ax.set_title(f"{run.rstrip('/').split('/')[-1]}: J and the errors against time", fontsize=9)
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(png, dpi=130)
    plt.close(fig)
    print(f"wrote {png}")


def growth(run, png):
    """Crack growth (pd_solver standalone with [pd.failure]): the reaction of
    the loaded points against their displacement, and the crack length
    against the reaction, one marker per step of growth.csv."""
    plt = pyplot()
    with open(f"{run}/growth.csv") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise ValueError(f"{run}/growth.csv has no rows")
    column = {k: np.array([float(r[k]) for r in rows]) for k in rows[0].keys()}
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4.2))
    left.plot(column["displacement"], column["reaction"], "k.-", lw=0.8, ms=4)
    left.set_xlabel("loaded displacement")
    left.set_ylabel("reaction of the loaded points")
    left.set_title("load against displacement", fontsize=9)
    if np.isfinite(column["crack_length"]).any():
        right.plot(column["reaction"], column["crack_length"], "r.-", lw=0.8, ms=4)
    else:
        right.text(0.5, 0.5, "no crack length ([pd.failure] crack_tip not given)", ha="center",
                   transform=right.transAxes, fontsize=8)
    right.set_xlabel("reaction of the loaded points")
    right.set_ylabel("crack length")
    right.set_title("crack length against load", fontsize=9)
    for ax in (left, right):
        ax.grid(True, lw=0.3)
    fig.suptitle(f"{run.rstrip('/').split('/')[-1]}: crack growth, {len(rows)} steps", fontsize=9)
    fig.tight_layout()
    fig.savefig(png, dpi=130)
    plt.close(fig)
    print(f"wrote {png}")


# The FE field at points ---------------------------------------------------------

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
    fe = load_fe(run, prefix)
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
