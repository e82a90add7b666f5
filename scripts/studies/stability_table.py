#!/usr/bin/python3
"""Markdown table of a stability study (scripts/studies/study_stability.sh).

    stability_table.py --out DIR --rows ROW,ROW,...

Per row, from the run folder: exit status and the launcher's last line, the
coordinator's stop reason, evaluations and J/J0, PD size (points, bonds per
point, K_FF nonzeros, CHOLMOD peak memory), FE factorization time, the condition estimates both solvers log
after factorizing (a power-iteration lower estimate of κ(K_FF)), the
coordinator's condition estimate of the coupling's least-squares matrix A
(method = "least_squares": the 1-norm estimate of R of the column-scaled A;
κ(AᵀA) = κ(A)² is what L-BFGS faces), and for
rows that only rescale the problem (K*, load*) the deviation of the optimal
controls from the base row's, rescaled (linearity: it should be round-off)."""
import argparse, os, re, sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import obm_study  # noqa: E402

def read(path):
    try:
        return open(path, errors="replace").read()
    except OSError:
        return ""

def controls(folder):
    text = read(os.path.join(folder, "controls.txt")).split("\n")[2:]
    return [float(x) for x in text if x.strip()]

def rms_split(folder):
    """rms of the nonlocal and of the local optimal controls (displacements)."""
    text = read(os.path.join(folder, "controls.txt"))
    m = re.match(r"# optimal controls: (\d+) nonlocal", text)
    c = controls(folder)
    if not m or not c:
        return "—"
    n = int(m.group(1))
    r = lambda v: (sum(x * x for x in v) / len(v)) ** 0.5 if v else 0.0
    return f"{r(c[:n]):.3e}, {r(c[n:]):.3e}"

def reference_error(folder):
    """Last error_reference_weighted_relative in history.csv (pure-PD reference), if any."""
    lines = read(os.path.join(folder, "history.csv")).strip().split("\n")
    if len(lines) < 2:
        return "—"
    head = lines[0].split(",")
    keys = [k for k in head if k.endswith("error_reference_weighted_relative")]
    if not keys:
        return "—"
    i = head.index(keys[0])
    first, last = lines[1].split(","), lines[-1].split(",")
    return f"{float(first[i]):.2e} → {float(last[i]):.2e}"

def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", metavar="DIR", help="the study's folder (one run folder per row)")
    parser.add_argument("--rows", metavar="ROW,ROW,...", help="the rows, in the table's order")
    args = obm_study.parse_args(parser, ("out", "rows*"))
    if not args.out or not args.rows:
        parser.error("--out DIR and --rows ROW,... are required")
    out, rows = args.out, args.rows.replace(",", " ").split()
    base = controls(os.path.join(out, "base"))
    print("| row | exit | stop reason | evaluations | J/J0 | PD points, bonds/pt, K_FF nnz, CHOLMOD peak | FE factor s | κ(K_FF) ≥ PD, FE | κ(A) of the coupling (κ₁ of R) | rescaled controls vs base | rms ν_n, rms ν_l | PD error vs pure-PD reference (start → end) | last line |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for row in rows:
        folder = os.path.join(out, row)
        console = read(os.path.join(out, row + ".console")).strip().split("\n")
        last = console[-1] if console else ""
        ok = last.startswith("obm: finished")
        coord = read(os.path.join(folder, "coordinator.log"))
        m = re.search(r"coordinator: (.*?) after (\d+) evaluations(?: \([^)]*\))?, J/J0 = ([0-9.e+-]+)", coord)
        stop, evals, jj = (m.group(1), m.group(2), m.group(3)) if m else ("—", "—", "—")
        pd = read(os.path.join(folder, "nonlocal.log"))
        pts = re.search(r"points (\d+)", pd)
        bonds = re.search(r"\(([0-9.]+) per point\)", pd)
        nnz = re.search(r"with (\d+) nonzeros in its lower triangle", pd)
        peak = re.search(r"peak memory ([0-9.]+) MiB", pd)
        pd_cell = ", ".join(x.group(1) if x else "—" for x in (pts, bonds, nnz)) + (f", {float(peak.group(1)):.0f} MiB" if peak else ", —")
        fe = read(os.path.join(folder, "local.log"))
        fet = re.search(r"CHOLMOD .*factorization in ([0-9.]+) s", fe)
        kappas = [re.search(r"kappa\(K_FF\) >= ([0-9.e+-]+)", log) for log in (pd, fe)]
        kappa_cell = ", ".join(f"{float(k.group(1)):.1e}" if k else "—" for k in kappas)
        kappa_a = re.search(r"kappa_1\(R\) ~ ([0-9.e+-]+)", coord)
        kappa_a = f"{float(kappa_a.group(1)):.1e}" if kappa_a else "—"
        dev = "—"
        factor = None
        if row.startswith("K"):
            factor = 1.0                          # Dirichlet data fixes the displacements: u does not depend on K
        elif row.startswith("load"):
            factor = 1.0 / float(row[4:])
        if factor is not None and base:
            c = controls(folder)
            if c and len(c) == len(base):
                scale = max(abs(x) for x in base)
                dev = f"{max(abs(factor * x - y) for x, y in zip(c, base)) / scale:.1e}"
        stop = stop.replace("|", "\\|")
        print(f"| {row} | {'0' if ok else 'FAILED'} | {stop} | {evals} | {jj} | {pd_cell} | {fet.group(1)[:5] if fet else '—'} | {kappa_cell} | {kappa_a} | {dev} | {rms_split(folder)} | {reference_error(folder)} | {last[:110].replace('|', '/')} |")

if __name__ == "__main__":
    main()
