#!/usr/bin/python3
"""What the position-aware LPS correction (pd.surface_correction) does to the
worked example's plate (docs/scenes.md, "A worked example: a plate with a
slit"): a plate 40 × 40 × 2 mm, 2δ thick, where plain LPS carries 15 % more
stress than FE under the same grip displacement.

    scripts/studies/study_plate_correction.py [--out DIR]

Runs, each a `scripts/obm run`: the pure-PD twin configs/plate_slit_pd.toml
with and without its slit, plain LPS (lattice FFT) and position-aware
(matrix_free, the path that carries it); and the coupled configs/plate_slit.toml
plain and position-aware (its PD box on CHOLMOD either way). Reports per run:
the stress at the grips (Σ V b_y over the held layer y > 20 − δ, over W·B),
against E ε = 70 MPa (the slit-free plate in FE), the crack opening at the
slit's centre (the jump of u_y between the lattice rows y = ±h/2, averaged
through the thickness at x = ±h/2), and for the coupled runs the models'
disagreement over the overlap from the coordinator's last line. Writes
DIR/plate.md (the table of docs/surface_effects.md) and DIR/plate.csv.
"""
import argparse
import csv
import os
import re
import subprocess
import sys

import h5py
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from obm_study import ROOT  # noqa: E402
import obm_study  # noqa: E402

H = 1.0 / 3.0
W, B, STRAIN, E = 40.0, 2.0, 1e-3, 70e3
CORRECTED = 'surface_correction = "position_aware"\n'


def variant(text, slit, corrected, pure):
    """The scene text with its slit or without, plain LPS or corrected."""
    if not slit:
        text = re.sub(r"\[\[pd\.bond_filters\]\].*?(?=\n\[|\Z)", "", text, flags=re.S)
    if corrected:
        if pure:
            text = text.replace('solver = "lattice_fft"', 'solver = "matrix_free"')
        text = text.replace("[pd]\n", "[pd]\n" + CORRECTED, 1)
    return text


def run(out, name, text):
    folder = os.path.join(out, name)
    path = folder + ".toml"
    with open(path, "w") as f:
        f.write(text)
    if not os.path.exists(os.path.join(folder, "pd_solution.h5")):
        log = subprocess.run([os.path.join(ROOT, "scripts", "obm"), "run", path, "--out", folder, "--no-plots"],
                             capture_output=True, text=True)
        if log.returncode != 0:
            sys.exit(f"{name}: scripts/obm run failed ({log.returncode}):\n{log.stdout[-3000:]}{log.stderr[-3000:]}")
        with open(folder + ".out", "w") as f:
            f.write(log.stdout + log.stderr)
    return folder


def grip_stress(folder):
    """Σ V b_y over the held points at y > 0, over the section W·B (pure PD only)."""
    with h5py.File(os.path.join(folder, "pd_solution.h5"), "r") as f:
        x = f["mesh/coordinates"][()]
        volume = f["fields/volume"][()].reshape(-1)
        region = f["fields/region"][()].reshape(-1)
        b = f["fields/force_density"][()]
    held = (x[:, 1] > 0) & (region == 1)
    return abs(float(np.sum(volume[held] * b[held, 1]))) / (W * B)


def opening(folder):
    with h5py.File(os.path.join(folder, "pd_solution.h5"), "r") as f:
        x, u = f["mesh/coordinates"][()], f["fields/displacement"][()]
    near = np.isclose(np.abs(x[:, 0]), H / 2, atol=1e-6)
    up = near & np.isclose(x[:, 1], H / 2, atol=1e-6)
    lo = near & np.isclose(x[:, 1], -H / 2, atol=1e-6)
    return float(u[up, 1].mean() - u[lo, 1].mean())


def disagreement(folder):
    """The coordinator's "the models still differ by X rms ... (Y % ...)" words, if any."""
    with open(folder + ".out") as f:
        found = re.findall(r"models still differ by ([^ ]+) rms[^(]*\(([^ ]+) %", f.read())
    return found[-1] if found else ("", "")


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", metavar="DIR", default=os.path.join(ROOT, "runs", "plate_correction"),
                        help="where the runs and the table go (default runs/plate_correction)")
    args = obm_study.parse_args(parser, ())
    os.makedirs(args.out, exist_ok=True)
    pure = open(os.path.join(ROOT, "configs", "plate_slit_pd.toml")).read()
    coupled = open(os.path.join(ROOT, "configs", "plate_slit.toml")).read()
    # The coupled scene's FE mesh is a path relative to its scene file.
    coupled = coupled.replace('file = "plate_slit_hole.geo"',
                              f'file = "{os.path.join(ROOT, "configs", "plate_slit_hole.geo")}"')
    rows = []
    for corrected in (False, True):
        model = "position-aware" if corrected else "plain LPS"
        tag = "pa" if corrected else "lps"
        slit_free = run(args.out, f"pd_noslit_{tag}", variant(pure, False, corrected, True))
        slit = run(args.out, f"pd_slit_{tag}", variant(pure, True, corrected, True))
        both = run(args.out, f"coupled_{tag}", variant(coupled, True, corrected, False))
        rms, percent = disagreement(both)
        rows.append(dict(model=model, grip_stress_no_slit=grip_stress(slit_free), grip_stress_slit=grip_stress(slit),
                         opening_pure=opening(slit), opening_coupled=opening(both), overlap_rms=rms,
                         overlap_percent=percent))
        print(rows[-1], flush=True)
    with open(os.path.join(args.out, "plate.csv"), "w") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    load = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    with open(os.path.join(args.out, "plate.md"), "w") as f:
        f.write(f"Load at the end: {load}\n\n")
        f.write("| PD model | grip stress, no slit (MPa; E ε = 70) | grip stress, slit (MPa) | crack opening, pure PD "
                "(mm) | coupled (mm) | coupled vs pure PD | models' difference over the overlap (coupled) |\n"
                "|---|---|---|---|---|---|---|\n")
        for r in rows:
            f.write(f"| {r['model']} | {r['grip_stress_no_slit']:.2f} | {r['grip_stress_slit']:.2f} | "
                    f"{r['opening_pure']:.4e} | {r['opening_coupled']:.4e} | "
                    f"{100 * (r['opening_coupled'] / r['opening_pure'] - 1):+.2f} % | "
                    f"{r['overlap_rms']} rms ({r['overlap_percent']} %) |\n")
    print(open(os.path.join(args.out, "plate.md")).read())
    return 0


if __name__ == "__main__":
    sys.exit(main())
