#!/usr/bin/python3
"""Surface effects of the PD model, measured: the stress an intact PD plate
carries under the exact uniaxial field, against E ε (what FE carries: the
field is affine, and linear elements reproduce it exactly), as a function of
the plate's thickness t / δ, for the influence functions, both quadratures
and two δ / h; plain LPS and its position-aware correction
(pd.surface_correction = "position_aware").

    scripts/studies/study_surface.py [--out DIR] [--quick]

Each plate: L × W × t, its two ends |x| > L/2 − 2δ held by the affine field
u = (ε x, −ν ε y, −ν ε (z − t/2)) of uniaxial stress (a PD volume constraint),
the rest free. The stress is the end's reaction, Σ V_i b_x,i over the
constrained points at x > 0, over the section W t. The plate's other free
faces (y = ±W/2) stiffen it too; two widths (16δ and 24δ) remove that part
by σ(W) = σ_∞ + c / W, leaving the thickness's; a straight line in 1/t
through the plates of at least 2δ gives the bulk (no surface: what the
lattice makes of the LPS moduli), and each plate's surface effect is its
stress over the bulk's. Writes DIR/surface.csv and
DIR/surface.md (the table of docs/surface_effects.md); every run is a
`scripts/obm run` of a standalone PD scene (plain LPS on the lattice FFT,
the corrected model on the bond loop, which is the path that carries it).
"""
import argparse
import csv
import math
import os
import subprocess
import sys

import h5py
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from obm_study import ROOT  # noqa: E402
import obm_study  # noqa: E402
E, NU, STRAIN = 100.0, 0.25, 1e-3


CORRECTIONS = ("none", "position_aware")


def scene(t_layers, w_layers, l_layers, horizon, influence, quadrature, correction):
    h = 1.0
    L, W, t = l_layers * h, w_layers * h, t_layers * h
    return f"""[scene]
name = "surface"
mode = "nonlocal"
units = "mm, MPa"

[material]
youngs_modulus = {E}
poisson_ratio = {NU}

[pd]
spacing = {h}
horizon = {horizon}
influence = "{influence}"
quadrature = "{quadrature}"
solver = "{"lattice_fft" if correction == "none" else "matrix_free"}"
surface_correction = "{correction}"
cg_tolerance = 1e-12

[[pd.boxes]]
min = [{-L / 2}, {-W / 2}, 0.0]
max = [{L / 2}, {W / 2}, {t}]

[[pd.regions]]
kind = "dirichlet"
where = "abs(x) > {L / 2} - 2*delta"
u = ["{STRAIN}*x", "-{NU * STRAIN}*y", "-{NU * STRAIN}*(z - {t / 2})"]
"""


def carried_stress(run, section):
    with h5py.File(os.path.join(run, "pd_solution.h5"), "r") as f:
        x = f["mesh/coordinates"][:]
        fields = f["fields"]
        volume = fields["volume"][:].reshape(-1)
        region = fields["region"][:].reshape(-1)
        b = fields["force_density"][:]
    # The Dirichlet points (region 1 in pd_solution.h5) of the end at x > 0.
    held = (x[:, 0] > 0) & (region == 1)
    return abs(float(np.sum(volume[held] * b[held, 0]))) / section


def run_plate(out, name, text):
    folder = os.path.join(out, name)
    path = folder + ".toml"
    with open(path, "w") as f:
        f.write(text)
    if not os.path.exists(os.path.join(folder, "pd_solution.h5")):
        subprocess.run([os.path.join(ROOT, "scripts", "obm"), "run", path, "--out", folder, "--no-plots"],
                       check=True, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    return folder


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", metavar="DIR", default=os.path.join(ROOT, "runs", "surface"),
                        help="where the runs and the table go (default runs/surface)")
    parser.add_argument("--quick", action="store_true", help="a few plates only (one δ/h, one influence function)")
    args = obm_study.parse_args(parser, ("out",))
    out, quick = args.out, args.quick
    os.makedirs(out, exist_ok=True)
    ratios = [(2, 2.015), (3, 3.015)] if not quick else [(3, 3.015)]
    influences = ["smooth", "constant", "inverse_distance"] if not quick else ["smooth"]
    quadratures = ["full", "partial"] if not quick else ["full"]
    thicknesses = [1, 2, 3, 4, 6, 8] if not quick else [1, 2, 4]
    rows = []
    for m, horizon in ratios:
        for influence in influences:
            for quadrature in quadratures:
                group = [dict(delta_over_h=horizon, influence=influence, quadrature=quadrature,
                              t_over_delta=k * m / horizon) for k in thicknesses]
                for correction in CORRECTIONS:
                    prefix = "" if correction == "none" else "pa_"
                    for g, k in zip(group, thicknesses):
                        t_layers, l_layers = k * m, 12 * m
                        stresses = []
                        for w in (16, 24):
                            w_layers = w * m
                            name = f"d{m}_{influence}_{quadrature}_t{k}_w{w}" + ("" if correction == "none" else "_pa")
                            folder = run_plate(out, name, scene(t_layers, w_layers, l_layers, horizon, influence,
                                                                quadrature, correction))
                            stresses.append((w_layers, carried_stress(folder, w_layers * t_layers) / (E * STRAIN)))
                        (w1, r1), (w2, r2) = stresses
                        g.update({prefix + "ratio_w16": r1, prefix + "ratio_w24": r2,
                                  prefix + "ratio_wide": (w2 * r2 - w1 * r1) / (w2 - w1)})
                    # The bulk: the wide plate's ratio against 1/t, a straight line through
                    # the plates of at least 2δ, at 1/t = 0 (the lattice's own
                    # discretization of the LPS moduli, no surface).
                    fit = [g for g in group if g["t_over_delta"] >= 1.9]
                    slope, bulk = np.polyfit([1 / g["t_over_delta"] for g in fit],
                                             [g[prefix + "ratio_wide"] for g in fit], 1)
                    for g in group:
                        g[prefix + "bulk"] = bulk
                        g[prefix + "surface"] = g[prefix + "ratio_wide"] / bulk - 1
                for g in group:
                    print({k: (f"{v:.4f}" if isinstance(v, float) else v) for k, v in g.items()}, flush=True)
                rows += group
    with open(os.path.join(out, "surface.csv"), "w") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    load = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    with open(os.path.join(out, "surface.md"), "w") as f:
        f.write(f"Load at the end: {load}\n\n")
        f.write("| δ/h | influence | quadrature | t/δ | σ_PD/(Eε), W = 16δ | W = 24δ | W → ∞ | bulk (t, W → ∞) "
                "| thickness alone: σ(t)/σ_bulk − 1 | position-aware: W = 16δ | W → ∞ | bulk | thickness alone |\n"
                "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n")
        for r in rows:
            f.write(f"| {r['delta_over_h']} | {r['influence']} | {r['quadrature']} | {r['t_over_delta']:.2f} | "
                    f"{r['ratio_w16']:.4f} | {r['ratio_w24']:.4f} | {r['ratio_wide']:.4f} | {r['bulk']:.4f} | "
                    f"{100 * r['surface']:+.1f} % | {r['pa_ratio_w16']:.4f} | {r['pa_ratio_wide']:.4f} | "
                    f"{r['pa_bulk']:.4f} | {100 * r['pa_surface']:+.1f} % |\n")
    print(open(os.path.join(out, "surface.md")).read())
    return 0


if __name__ == "__main__":
    sys.exit(main())
