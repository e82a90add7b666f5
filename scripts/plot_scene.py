#!/usr/bin/python3
"""Post-processing of scene runs (numbers and PNGs), used by tests/scenes and
the scene_*.sh / study_*.sh scripts. Reads the outputs of scripts/obm runs:
history.csv, pd_solution.h5, fe_solution.h5, pd_constraints.csv.

  plot_scene.py summary RUN                 final J/J0, errors (key = value lines)
  plot_scene.py symmetry RUN AXIS ODD       mirror x_AXIS -> -x_AXIS; ODD = components that flip
  plot_scene.py deformed RUN PNG [SCALE]    deformed shape (PD points and FE nodes), magnified
                                            (by default the largest displacement is a tenth of the body)
  plot_scene.py history RUN PNG             J/J0 and errors against wall time (every evaluation)
  plot_scene.py constraints RUN PNG WHERE   u and b in eta_c where WHERE (python expr in x) holds
  plot_scene.py compare RUN_A RUN_B         max |u_A - u_B| / max |u_B| over the PD points
  plot_scene.py swap RUN REF                FE-FE swap scene: both sides' nodal displacements
                                            (fe_nonlocal_solution.h5, fe_solution.h5) against
                                            one FE solve of the whole domain (REF/fe_solution.h5),
                                            nodes matched by coordinates (a missing node is an error)

Errors are plotted in the volume-weighted norm sqrt(sum V_i |e_i|^2) unless
the column says error_l2 (paper eq. 13).
"""
import csv
import sys

import numpy as np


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


def summary(run):
    rows = read_history(run)
    last = rows[-1]
    best = min(rows, key=lambda r: float(r["J_over_J0"]))
    print(f"evaluations = {len(rows)}")
    print(f"wall_time_s = {float(last['wall_time_s']):.6g}")
    print(f"J0 = {float(rows[0]['J']):.6e}")
    print(f"J_over_J0_best = {float(best['J_over_J0']):.6e}")
    for k, v in last.items():
        if "error" in k:
            print(f"{k} = {float(v):.6e}")


def mirror_error(x, u, axis, odd):
    """max |u(x) - M u(Mx)| / max |u| over points whose mirror image exists."""
    key = lambda p: tuple(np.round(p, 6))
    index = {key(p): i for i, p in enumerate(x)}
    sign = np.ones(3)
    for c in odd:
        sign[c] = -1.0
    worst = np.zeros(3)
    pairs = 0
    for i, p in enumerate(x):
        q = p.copy()
        q[axis] = -q[axis]
        j = index.get(key(q))
        if j is None:
            continue
        pairs += 1
        worst = np.maximum(worst, np.abs(u[i] - sign * u[j]))
    scale = np.abs(u).max()
    return worst / scale, pairs


def symmetry(run, axis, odd):
    names = "xyz"
    a = names.index(axis)
    odd_c = [names.index(c) for c in odd]
    def pd_field():
        pd = load_pd(run)
        return pd["points"], pd["displacement"]

    def fe_field():
        fe = load_fe(run)
        return fe["x"], fe["u"]

    for name, load in (("pd", pd_field), ("fe", fe_field)):
        try:
            x, u = load()
        except OSError:
            if name == "fe":  # a run without an FE side
                continue
            raise
        err, n = mirror_error(x, u, a, odd_c)
        for c in range(3):
            kind = "odd" if c in odd_c else "even"
            print(f"{name}.u_{names[c]}_{kind}_asymmetry = {err[c]:.3e}")
        print(f"{name}.mirror_pairs = {n}")


# Fields a run can hold, each a set of points and their displacements.
FIELD_FILES = (("pd_solution.h5", "PD points"), ("fe_solution.h5", "FE nodes"),
               ("fe_nonlocal_solution.h5", "FE nodes (nonlocal side)"))
MAX_PLOTTED_POINTS = 60000  # beyond, every k-th point: a scatter of millions takes minutes


def fields(run):
    """[(label, points, displacements)] of the field files the run wrote."""
    import os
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
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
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
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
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


def read_constraints(run):
    data = np.loadtxt(f"{run}/pd_constraints.csv", delimiter=",", comments=("#", "x"))
    return data


def constraints(run, png, where):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    d = read_constraints(run)
    x = d[:, 0]
    keep = eval(where, {"np": np}, {"x": x, "y": d[:, 1], "z": d[:, 2]})
    d = d[keep]
    # Figures 10-11: the mid-plane z ~ 0 slice, fields against x and y.
    zmid = d[np.argmin(np.abs(d[:, 2])), 2]
    s = d[np.isclose(d[:, 2], zmid)]
    fig, axes = plt.subplots(2, 3, figsize=(13, 6.5))
    names = ["u_x", "u_y", "u_z", "b_x", "b_y", "b_z"]
    for k, ax in enumerate(axes.flat):
        sc = ax.scatter(s[:, 0], s[:, 1], c=s[:, 4 + k], s=30, marker="s", cmap="coolwarm")
        fig.colorbar(sc, ax=ax)
        ax.set_title(f"{names[k]} (z = {zmid:.3g})")
        ax.set_xlabel("x")
        ax.set_ylabel("y")
    fig.suptitle(f"nonlocal volume constraints in eta_c ({where}): displacement and force density")
    fig.tight_layout()
    fig.savefig(png, dpi=120)
    print(f"wrote {png}")


def compare(run_a, run_b):
    a, b = load_pd(run_a), load_pd(run_b)
    key = lambda p: tuple(np.round(p, 6))
    index = {key(p): i for i, p in enumerate(b["points"])}
    diff = 0.0
    n = 0
    for i, p in enumerate(a["points"]):
        j = index.get(key(p))
        if j is None:
            continue
        n += 1
        diff = max(diff, np.abs(a["displacement"][i] - b["displacement"][j]).max())
    print(f"matched_points = {n}")
    print(f"relative_difference = {diff / np.abs(b['displacement']).max():.3e}")


def swap(run, ref):
    r = load_fe(ref)
    scale = 1e-9 * np.abs(r["x"]).max()
    key = lambda p: tuple(np.round(p / scale).astype(np.int64))
    index = {key(p): i for i, p in enumerate(r["x"])}
    umax = np.abs(r["u"]).max()
    worst = 0.0
    for prefix, side in (("fe_nonlocal", "nonlocal"), ("fe", "local")):
        s = load_fe(run, prefix)
        idx = []
        for p in s["x"]:
            j = index.get(key(p))
            if j is None:
                sys.exit(f"swap: node {p} of the {side} mesh is not a node of the reference mesh")
            idx.append(j)
        e = s["u"] - r["u"][idx]
        rel_max = np.abs(e).max() / umax
        rel_l2 = np.linalg.norm(e) / np.linalg.norm(r["u"][idx])
        worst = max(worst, rel_max, rel_l2)
        print(f"{side}_nodes = {len(idx)}")
        print(f"{side}_max_relative = {rel_max:.3e}")
        print(f"{side}_l2_relative = {rel_l2:.3e}")
    print(f"reference_max_abs_u = {umax:.6e}")
    print(f"worst_relative = {worst:.3e}")


if __name__ == "__main__":
    cmd, args = sys.argv[1], sys.argv[2:]
    if cmd == "summary":
        summary(args[0])
    elif cmd == "symmetry":
        symmetry(args[0], args[1], args[2] if len(args) > 2 else "")
    elif cmd == "deformed":
        deformed(args[0], args[1], float(args[2]) if len(args) > 2 else None)
    elif cmd == "history":
        history(args[0], args[1])
    elif cmd == "constraints":
        constraints(args[0], args[1], args[2])
    elif cmd == "compare":
        compare(args[0], args[1])
    elif cmd == "swap":
        swap(args[0], args[1])
    else:
        sys.exit(__doc__)
