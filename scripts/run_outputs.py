#!/usr/bin/python3
"""The standard plots of a run and one line per file of its folder: what
scripts/obm prints at the end of a run that wrote its outputs.

    scripts/run_outputs.py RUN_DIR [--no-plots]

deformed.png  the deformed shape (PD points, FE nodes), when the run wrote fields
history.png   J/J0 and the solvers' errors against wall time, from history.csv
growth.png    load against displacement and crack length against load, from growth.csv

Plotting never fails a run: without matplotlib (or numpy, h5py), or when a
plot fails, one line says so and the listing follows. Exit status 0 unless
RUN_DIR is not a folder.
"""
import contextlib
import fnmatch
import io
import os
import sys
import time

# What each file of a run folder is, by name (first match wins).
DESCRIPTIONS = [
    ("scene.toml", "the scene as given (a copy; the programs read the original)"),
    ("launch-plan.sh", "what the launcher started: programs, arguments, bus settings"),
    ("launcher.log", "the launcher's log: what was started, how each process ended"),
    ("coordinator.log", "the coordinator's log: iterations, stopping rule, messaging time"),
    ("nonlocal.log", "the nonlocal participant's log"),
    ("local.log", "the local participant's log"),
    ("standalone.log", "the solver's log"),
    ("with.log", "the extra process's log (--with)"),
    ("lcm-logger.log", "lcm-logger's messages (--record)"),
    ("bus.lcmlog", "the recorded bus (--record): scripts/lcmlog_summary.py, lcm-logplayer"),
    ("history.csv", "one row per iterate: J, J/J0, gradient, the solvers' errors, solves so far"),
    ("controls.txt", "the optimal controls, the nonlocal side's then the local side's (its first line counts each)"),
    ("checkpoint.txt", "the coordinator's checkpoint (scripts/obm run SCENE --resume checkpoint.txt)"),
    ("pd_solution.h5", "PD points, volumes and displacements (HDF5)"),
    ("pd_solution.xdmf", "ParaView view of pd_solution.h5 (XDMF)"),
    ("pd_constraints.csv", "the PD volume constraints in eta_c: position, displacement, force density"),
    ("fe_solution.h5", "FE mesh and nodal displacements (HDF5)"),
    ("fe_solution.xdmf", "ParaView view of fe_solution.h5 (XDMF)"),
    ("fe_controls.csv", "the FE Dirichlet controls on Gamma_c: node, position, displacement"),
    ("fe_nonlocal_controls.csv", "the controls of fe_solver playing the nonlocal side: node, position, displacement"),
    ("fe_nonlocal_solution.h5", "the nonlocal side's FE mesh and displacements (HDF5)"),
    ("fe_nonlocal_solution.xdmf", "ParaView view of fe_nonlocal_solution.h5 (XDMF)"),
    ("growth.csv", "crack growth, one row per load step: load factor, reaction, displacement, crack length, bonds"),
    ("growth_fields.h5", "crack growth: the fields of every step (HDF5, a group per step)"),
    ("growth_fields.xdmf", "ParaView time series of growth_fields.h5 (XDMF temporal collection)"),
    ("growth_checkpoint.txt", "crack growth checkpoint: last step and broken bonds (pd_solver standalone SCENE --resume DIR)"),
    ("resolved_*.toml", "the scene as this program resolved it (defaults filled in)"),
    ("deformed.png", "plot: deformed shape, displacements magnified (XY projection)"),
    ("history.png", "plot: J/J0 and the errors against wall time"),
    ("growth.png", "plot: load against displacement, crack length against load"),
    ("*.png", "plot"),
    ("*.log", "a process's log"),
]


def describe(name):
    return next((what for pattern, what in DESCRIPTIONS if fnmatch.fnmatch(name, pattern)), "written by the run")


def human(size):
    for unit in ("B", "KiB", "MiB", "GiB"):
        if size < 1024 or unit == "GiB":
            return f"{size:.0f} {unit}" if unit == "B" else f"{size:.1f} {unit}"
        size /= 1024


def plots(run):
    """Writes the standard PNGs the run's outputs allow; one line each."""
    start, cpu_start = time.monotonic(), time.process_time()
    try:
        import matplotlib  # noqa: F401  (only whether it is there)
        import numpy  # noqa: F401
    except ImportError as e:
        print(f"obm: no plots: {e.name} is not installed (scripts/install-deps.sh installs python3-{e.name})")
        return
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "studies"))
    import obm_study

    wanted = []
    if any(os.path.exists(os.path.join(run, f)) for f, _ in obm_study.FIELD_FILES):
        wanted.append(("deformed.png", obm_study.deformed))
    if os.path.exists(os.path.join(run, "history.csv")):
        wanted.append(("history.png", obm_study.history))
    if os.path.exists(os.path.join(run, "growth.csv")):
        wanted.append(("growth.png", obm_study.growth))
    written = []
    for png, plot in wanted:
        try:
            with contextlib.redirect_stdout(io.StringIO()):  # its "wrote ..." would repeat the listing
                plot(run, os.path.join(run, png))
            written.append(png)
        except Exception as e:  # a plot is a convenience: say why, never fail the run
            print(f"obm: no {png}: {type(e).__name__}: {e}")
    if written:
        # CPU time too: on a busy machine the wall time says little about the plots.
        print(f"obm: plotted {', '.join(written)} in {time.monotonic() - start:.1f} s "
              f"({time.process_time() - cpu_start:.1f} s of CPU)")


def listing(run):
    names = sorted(n for n in os.listdir(run) if os.path.isfile(os.path.join(run, n)))
    width = max((len(n) for n in names), default=0)
    print(f"obm: the run folder {run} holds:")
    for n in names:
        size = human(os.path.getsize(os.path.join(run, n)))
        print(f"  {n:{width}s} {size:>10s}  {describe(n)}")


def main(argv):
    args = [a for a in argv[1:] if a != "--no-plots"]
    if len(args) != 1 or not os.path.isdir(args[0]):
        print(__doc__, file=sys.stderr)
        return 2
    run = args[0]
    if "--no-plots" not in argv:
        plots(run)
    listing(run)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
