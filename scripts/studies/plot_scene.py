#!/usr/bin/python3
"""Post-processing of scene runs (numbers and PNGs), used by tests/scenes and
the studies (scripts/studies/). Reads the outputs of scripts/obm runs:
history.csv, pd_solution.h5, fe_solution.h5, pd_constraints.csv. A command
only: what other scripts share is in obm_study.py next to it.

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
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from obm_study import deformed, history, load_fe, load_pd, read_history  # noqa: E402
import obm_study  # noqa: E402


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
    key = obm_study.point_key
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


def read_constraints(run):
    data = np.loadtxt(f"{run}/pd_constraints.csv", delimiter=",", comments=("#", "x"))
    return data


def constraints(run, png, where):
    plt = obm_study.pyplot()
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
    key = obm_study.point_key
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
    if len(sys.argv) < 2 or sys.argv[1] in ("-h", "--help"):
        print(__doc__)
        sys.exit(0 if len(sys.argv) > 1 else 2)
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
