#!/usr/bin/python3
"""Where coupling pays: the big block of configs/big_block.toml (a 60 mm cube
in uniaxial tension with a 3 mm square crack inside it, PD only in the
12 mm cube around the crack, a 125th of the body) against whole-body pure PD
(scripts/studies/big_block_pd.toml) on the same lattice, at several resolutions.

    scripts/studies/study_big_block.py [--out DIR] [--cells "180 240 270 320"]

--cells: lattice cells along the block's 60 mm edge, one level each
(h = 60/cells, δ = 3h; a multiple of 10 keeps the PD box's faces, at ±6, on
lattice planes and the crack's plane between two). Per level: the coupled run, and the whole-body pure-PD run
where its memory estimate lets it run (`pd_solver check` asks first; the
refusal is recorded). At the coarsest level also the two models' own
difference: whole-body PD without the crack against pure FE of the whole
block (configs/fe_big_block.toml); and the PD box alone, η_c held by the
affine field, once (standalone, set-up included: what one PD solve of the
region costs). Every run is a `scripts/obm run`,
sequential. Per run: wall time, CPU per side (the coordinator's last line),
solves, CG iterations, and the peak memory of all its processes together
(the sum of each one's VmHWM, sampled while it runs). Errors of the coupled
PD field against the whole-body PD of its level, near the crack (inside the
FE hole, max(|x|,|y|,|z|) < 3.5) and in the overlap (the rest of the PD box);
the crack opening at its centre (the jump of u_z across z = 0 between the
lattice rows z = ±h/2, mean of the four columns x, y = ±h/2) per run, and its
convergence across the levels. Writes DIR/big_block.csv, DIR/big_block.md
and DIR/big_block.png. Opt-in: about an hour on 2 cores.
"""
import argparse
import csv
import json
import os
import re
import subprocess
import sys
import threading
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from obm_study import ROOT  # noqa: E402
import obm_study  # noqa: E402

EDGE = 60.0
OBM = os.path.join(ROOT, "scripts", "obm")
PROCESSES = ("coordinator", "pd_solver", "fe_solver")


def at_level(text, cells):
    h = EDGE / cells
    text = re.sub(r"(?m)^spacing = .*$", f"spacing = {h!r}", text)
    return re.sub(r"(?m)^horizon = .*$", f"horizon = {3 * h!r}", text)


def without_crack(text):
    return re.sub(r"\[\[pd\.bond_filters\]\].*?(?=\n\[|\Z)", "", text, flags=re.S)


class MemorySampler:
    """The peak resident memory of a run's processes together: each process's
    VmHWM (its own high-water mark), summed over the processes whose command
    line names the run folder."""

    def __init__(self, folder):
        self.folder, self.peaks, self.stop = folder, {}, threading.Event()
        self.thread = threading.Thread(target=self.sample, daemon=True)
        self.thread.start()

    def sample(self):
        while not self.stop.is_set():
            for pid in os.listdir("/proc"):
                if not pid.isdigit():
                    continue
                try:
                    with open(f"/proc/{pid}/comm") as f:
                        if f.read().strip() not in PROCESSES:
                            continue
                    with open(f"/proc/{pid}/cmdline", "rb") as f:
                        if self.folder.encode() not in f.read():
                            continue
                    with open(f"/proc/{pid}/status") as f:
                        hwm = next((int(line.split()[1]) for line in f if line.startswith("VmHWM:")), 0)
                    self.peaks[pid] = max(self.peaks.get(pid, 0), hwm)
                except (FileNotFoundError, ProcessLookupError, PermissionError):
                    pass
            self.stop.wait(0.2)

    def total_mib(self):
        self.stop.set()
        self.thread.join()
        return sum(self.peaks.values()) / 1024.0


def run(out, name, text):
    """One `scripts/obm run` of the scene text; its figures. A run whose
    figures are on disk (DIR/NAME.json) from an earlier study with the same
    scene text is not made again."""
    folder = os.path.join(out, name)
    scene = folder + ".toml"
    saved = folder + ".json"
    if os.path.exists(saved) and os.path.exists(scene) and open(scene).read() == text:
        with open(saved) as f:
            return folder, json.load(f)
    with open(scene, "w") as f:
        f.write(text)
    memory = MemorySampler(folder)
    started = time.time()
    done = subprocess.run([OBM, "run", scene, "--out", folder, "--no-plots"], capture_output=True, text=True)
    wall = time.time() - started
    peak = memory.total_mib()
    with open(folder + ".console", "w") as f:
        f.write(done.stdout + done.stderr)
    if done.returncode != 0:
        sys.exit(f"{name}: scripts/obm run failed ({done.returncode}): {done.stdout[-2000:]}{done.stderr[-2000:]}")
    figures = figures_of(folder, name, wall, peak)
    with open(saved, "w") as f:
        json.dump(figures, f)
    return folder, figures


def figures_of(folder, name, wall, peak):
    """What a finished run's folder says, with its wall time and peak memory."""
    figures = dict(run=name, wall_s=wall, peak_mib=peak, cg_iterations=cg_iterations(folder))
    coordinator = os.path.join(folder, "coordinator.log")
    if os.path.exists(coordinator):
        last = open(coordinator).read()
        found = re.findall(r"compute: nonlocal ([0-9.]+) s, local ([0-9.]+) s", last)
        figures["pd_compute_s"], figures["fe_compute_s"] = map(float, found[-1])
        history = obm_study.read_history(folder)
        figures["evaluations"] = len(history)
        figures["forward_solves"] = history[-1]["forward_solves"]
        figures["adjoint_solves"] = history[-1]["adjoint_solves"]
    print(f"{name}: {wall:.1f} s, {peak:.0f} MiB together, {figures['cg_iterations']} CG iterations", flush=True)
    return figures


def cg_iterations(folder):
    total = 0
    for log in ("nonlocal.log", "standalone.log"):
        path = os.path.join(folder, log)
        if os.path.exists(path):
            total += sum(int(n) for n in re.findall(r"CG: (\d+) iterations", open(path).read()))
    return total


def refusal(text, out, name):
    """pd_solver check's refusal of a scene (its memory estimate), empty if it would run."""
    scene = os.path.join(out, name + ".toml")
    with open(scene, "w") as f:
        f.write(text)
    done = subprocess.run([obm_study.program("pd_solver"), "check", scene], capture_output=True, text=True)
    if done.returncode == 0:
        return ""
    why = (re.findall(r"error: (.*)", done.stdout + done.stderr) or [done.stderr.strip()])[-1]
    if "memory_limit_gib" not in why:
        sys.exit(f"{name}: pd_solver check refused the scene for another reason than its memory: {why}")
    return why


def opening(pd, h):
    x, u = pd["points"], pd["displacement"]
    near = np.isclose(np.abs(x[:, 0]), h / 2, atol=1e-6) & np.isclose(np.abs(x[:, 1]), h / 2, atol=1e-6)
    up = near & np.isclose(x[:, 2], h / 2, atol=1e-6)
    down = near & np.isclose(x[:, 2], -h / 2, atol=1e-6)
    return float(u[up, 2].mean() - u[down, 2].mean())


def region_errors(coupled, whole):
    points, u, ref = obm_study.matched_pd(coupled, whole)
    inner = np.abs(points).max(axis=1) < 3.5
    return obm_study.relative_l2(u[inner], ref[inner]), obm_study.relative_l2(u[~inner], ref[~inner])


def box_alone(coupled_text):
    """The coupled scene's PD box solved once on its own (standalone, the same
    path), η_c held by the crack-free block's affine field: what one PD solve
    of the region costs, set-up included."""
    text = coupled_text.replace('mode = "coupled"', 'mode = "nonlocal"')
    text = text.replace('kind = "control"', 'kind = "dirichlet"\nu = ["-0.33e-3*x", "-0.33e-3*y", "1e-3*z"]')
    text = re.sub(r"\[\[pd\.overlap\]\].*?(?=\n\[|\Z)", "", text, flags=re.S)
    text = re.sub(r"\[coordinator\].*?(?=\n\[pd\])", "", text, flags=re.S)
    return text[:text.index("[fe.mesh]")]


def own_difference(out, pure_pd, fe_scene):
    """Whole-body PD without the crack against pure FE of the whole block, at
    the PD box's points (P2 at corner nodes: the field is affine, so the
    corners' linear interpolant is FE's field)."""
    pd_folder, pd_figures = run(out, "own_pd", without_crack(pure_pd))
    fe_folder, fe_figures = run(out, "own_fe", fe_scene)
    pd = obm_study.load_pd(pd_folder)
    box = np.abs(pd["points"]).max(axis=1) < 6
    points, u = pd["points"][box], pd["displacement"][box]
    fe = obm_study.load_fe(fe_folder)
    # Up to 200 candidate cells: 24 missed a few points beside the grading's large cells.
    at = obm_study.p1_at(fe["x"], fe["u"], fe["cells"][:, :4], points, candidates=200)
    inner = np.abs(points).max(axis=1) < 3.5
    return (obm_study.relative_l2(at[inner], u[inner]), obm_study.relative_l2(at[~inner], u[~inner]),
            pd_figures, fe_figures)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", metavar="DIR", default=os.path.join(ROOT, "runs", "big_block"),
                        help="where the runs and the table go (default runs/big_block)")
    parser.add_argument("--cells", default="180 240 270 320", help="cells along the 60 mm edge, one level each")
    args = obm_study.parse_args(parser, ())
    out = os.path.abspath(args.out)
    os.makedirs(out, exist_ok=True)
    levels = [int(c) for c in args.cells.split()]
    if any(c % 10 for c in levels):
        sys.exit("--cells: each level must be a multiple of 10: of 5 for the PD box's faces (±6) to lie on lattice "
                 "planes, even for the crack's plane z = 0 to lie between two (an odd count puts points on it)")
    coupled_text = open(os.path.join(ROOT, "configs", "big_block.toml")).read().replace(
        'file = "big_block_hole.geo"', f'file = "{os.path.join(ROOT, "configs", "big_block_hole.geo")}"')
    pure_text = open(os.path.join(ROOT, "scripts", "studies", "big_block_pd.toml")).read()
    fe_text = open(os.path.join(ROOT, "configs", "fe_big_block.toml")).read().replace(
        'file = "big_block_hole.geo"', f'file = "{os.path.join(ROOT, "configs", "big_block_hole.geo")}"')
    # The models' own difference first, at the coarsest level; the table is
    # written again after every level, so a stopped study keeps what it measured.
    own_near, own_overlap, _, _ = own_difference(out, at_level(pure_text, levels[0]), fe_text)
    rows = []
    for cells in levels:
        h = EDGE / cells
        row = dict(cells=cells, h=h, whole_points=cells ** 3, region_points=round(12 / h) ** 3)
        pure = at_level(pure_text, cells)
        why = refusal(pure, out, f"pure_pd_{cells}")
        if why:
            row["pure_pd_refused"] = why
            print(f"pure PD at {cells} cells refused: {why}", flush=True)
        else:
            folder, figures = run(out, f"pure_pd_{cells}", pure)
            row.update({f"pure_{k}": v for k, v in figures.items() if k != "run"})
            row["pure_opening"] = opening(obm_study.load_pd(folder), h)
            row["pure_folder"] = folder
        _, alone = run(out, f"box_alone_{cells}", box_alone(at_level(coupled_text, cells)))
        row["box_alone_wall_s"] = alone["wall_s"]
        folder, figures = run(out, f"coupled_{cells}", at_level(coupled_text, cells))
        row.update({f"coupled_{k}": v for k, v in figures.items() if k != "run"})
        row["coupled_opening"] = opening(obm_study.load_pd(folder), h)
        if "pure_folder" in row:
            row["error_near"], row["error_overlap"] = region_errors(folder, row["pure_folder"])
            row["speedup"] = row["pure_wall_s"] / row["coupled_wall_s"]
            row["memory_ratio"] = row["coupled_peak_mib"] / row["pure_peak_mib"]
        row["pd_compute_over_box_alone"] = row["coupled_pd_compute_s"] / row["box_alone_wall_s"]
        rows.append(row)
        write_outputs(out, rows, own_near, own_overlap)
    return 0


def convergence(rows):
    """The coupled crack opening's observed order from each three successive levels."""
    orders = []
    for a, b, c in zip(rows, rows[1:], rows[2:]):
        d1, d2 = a["coupled_opening"] - b["coupled_opening"], b["coupled_opening"] - c["coupled_opening"]
        # d1/d2 = (h_a^p - h_b^p)/(h_b^p - h_c^p), solved for p by bisection.
        f = lambda p: (a["h"] ** p - b["h"] ** p) / (b["h"] ** p - c["h"] ** p) - d1 / d2
        lo, hi = 0.05, 6.0
        if d1 * d2 <= 0 or f(lo) * f(hi) > 0:
            orders.append(float("nan"))
            continue
        for _ in range(80):
            mid = (lo + hi) / 2
            lo, hi = (mid, hi) if f(lo) * f(mid) > 0 else (lo, mid)
        orders.append((lo + hi) / 2)
    return orders


def write_outputs(out, rows, own_near, own_overlap):
    fields = sorted({k for r in rows for k in r if k != "pure_folder"})
    with open(os.path.join(out, "big_block.csv"), "w") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        w.writerows([{k: v for k, v in r.items() if k != "pure_folder"} for r in rows])
    load = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    orders = convergence(rows)

    def cell(r, key, fmt):
        return format(r[key], fmt) if key in r else "—"

    with open(os.path.join(out, "big_block.md"), "w") as f:
        f.write(f"Load at the end: {load}\n\n")
        f.write("| cells | h | whole-body points | PD box points | pure PD: wall s | CG its | peak MiB | "
                "coupled: wall s | PD CPU s | FE CPU s | evaluations | solves (fwd + adj) | CG its | peak MiB "
                "(all processes) | pure / coupled wall | coupled / pure memory | error near the crack | "
                "error in the overlap | opening pure (mm) | opening coupled (mm) | PD box alone: wall s | "
                "coupled PD CPU / box alone |\n")
        f.write("|" + "---|" * 22 + "\n")
        for r in rows:
            solves = f"{r['coupled_forward_solves']} + {r['coupled_adjoint_solves']}"
            f.write(f"| {r['cells']} | {r['h']:.4g} | {r['whole_points']:,} | {r['region_points']:,} | "
                    f"{cell(r, 'pure_wall_s', '.1f')} | {cell(r, 'pure_cg_iterations', 'd')} | "
                    f"{cell(r, 'pure_peak_mib', '.0f')} | {r['coupled_wall_s']:.1f} | {r['coupled_pd_compute_s']:.1f} | "
                    f"{r['coupled_fe_compute_s']:.1f} | {r['coupled_evaluations']} | {solves} | "
                    f"{r['coupled_cg_iterations']} | {r['coupled_peak_mib']:.0f} | {cell(r, 'speedup', '.2f')} | "
                    f"{cell(r, 'memory_ratio', '.3f')} | {cell(r, 'error_near', '.2e')} | "
                    f"{cell(r, 'error_overlap', '.2e')} | {cell(r, 'pure_opening', '.5e')} | "
                    f"{r['coupled_opening']:.5e} | {r['box_alone_wall_s']:.1f} | "
                    f"{r['pd_compute_over_box_alone']:.1f} |\n")
        for r in rows:
            if "pure_pd_refused" in r:
                f.write(f"\nPure PD at {r['cells']} cells: refused by its memory estimate: {r['pure_pd_refused']}\n")
        f.write(f"\nThe models' own difference (no crack; pure FE against pure PD at the PD box's points, "
                f"{rows[0]['cells']} cells): {own_near:.2e} near the crack, {own_overlap:.2e} in the overlap.\n")
        if orders:
            f.write("\nObserved order of the coupled crack opening, from three successive levels: " +
                    ", ".join(f"{p:.2f}" for p in orders) + "\n")
    plot(out, rows)
    print(open(os.path.join(out, "big_block.md")).read())


def plot(out, rows):
    plt = obm_study.pyplot()
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.2))
    pure = [r for r in rows if "pure_wall_s" in r]
    left.plot([r["whole_points"] for r in pure], [r["pure_wall_s"] for r in pure], "o-", label="whole-body pure PD")
    left.plot([r["whole_points"] for r in rows], [r["coupled_wall_s"] for r in rows], "s-", label="coupled")
    for r in rows:
        if "pure_pd_refused" in r:
            left.axvline(r["whole_points"], color="grey", ls=":", label="pure PD refused (memory)")
    left.set_xscale("log"), left.set_yscale("log")
    left.set_xlabel("whole-body lattice points"), left.set_ylabel("wall time (s)")
    left.legend(), left.grid(True, which="both", alpha=0.3)
    right.plot([r["whole_points"] for r in pure], [r["speedup"] for r in pure], "o-")
    right.axhline(1, color="grey", lw=0.8)
    right.set_xscale("log")
    right.set_xlabel("whole-body lattice points"), right.set_ylabel("pure PD wall / coupled wall")
    right.set_title("coupling pays above 1"), right.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "big_block.png"), dpi=120)


if __name__ == "__main__":
    sys.exit(main())
