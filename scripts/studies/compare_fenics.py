#!/usr/bin/python3
"""fe_solver's quadratic tetrahedra against an independent FE code: FEniCS
(DOLFIN 2019, Debian's python3-dolfin), P2 Lagrange, on the same mesh.

    scripts/studies/compare_fenics.py [--out DIR] [--size H]

A bar [0,2]×[0,1]×[0,1], clamped at x = 0, under a constant traction on
x = 2 and a constant body force: loads that both codes integrate exactly
(fe_solver's face rule has degree 4 and its load rule degree 5; FEniCS picks
the degree of each form, 2 here), and stiffness matrices both integrate
exactly on straight-sided tetrahedra (degree 2). fe_solver solves with
CHOLMOD, FEniCS with a direct LU; the mesh is the one fe_solver writes
(fe_solution.h5: its nodes, and its P2 cells in XDMF's order, vertices first),
read into DOLFIN as P1 cells whose P2 dofs sit at the same edge midpoints.
Prints the largest nodal difference relative to the largest displacement;
exit 1 when it exceeds 1e-10. Opt-in: scripts/studies/compare_fenics.sh installs
python3-dolfin and builds first.
"""
import argparse
import os
import subprocess
import sys

import h5py
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import obm_study  # noqa: E402
E, NU = 200e3, 0.3
TRACTION = (10.0, 5.0, -2.0)
BODY_FORCE = (0.0, -3.0, 1.0)
TOLERANCE = 1e-10


def scene(size):
    return f"""[scene]
name = "fenics_comparison"
mode = "local"
[material]
youngs_modulus = {E}
poisson_ratio = {NU}
[fe]
solver = "cholmod"
body_force = ["{BODY_FORCE[0]}", "{BODY_FORCE[1]}", "{BODY_FORCE[2]}"]
[fe.mesh]
element = "tet"
order = 2
size = {size}
[[fe.mesh.box]]
min = [0.0, 0.0, 0.0]
max = [2.0, 1.0, 1.0]
[[fe.dirichlet]]
where = {{ x = 0.0 }}
value = ["0", "0", "0"]
[[fe.traction]]
where = {{ x = 2.0 }}
value = ["{TRACTION[0]}", "{TRACTION[1]}", "{TRACTION[2]}"]
"""


def run_fe_solver(out, size):
    os.makedirs(out, exist_ok=True)
    scene_file = os.path.join(out, "fenics_comparison.toml")
    with open(scene_file, "w") as f:
        f.write(scene(size))
    run_dir = os.path.join(out, "fe_run")
    subprocess.run([obm_study.program("fe_solver"), "standalone", scene_file, "--run-dir", run_dir,
                    "--log-level", "warning"], check=True)
    with h5py.File(os.path.join(run_dir, "fe_solution.h5"), "r") as h5:
        return (np.array(h5["/mesh/coordinates"]), np.array(h5["/mesh/topology"]),
                np.array(h5["/fields/displacement"]).reshape(-1, 3))


def solve_fenics(coordinates, cells):
    import dolfin as df

    df.set_log_level(df.LogLevel.WARNING)
    vertices = np.unique(cells[:, :4])
    renumber = -np.ones(len(coordinates), dtype=np.int64)
    renumber[vertices] = np.arange(len(vertices))
    mesh = df.Mesh()
    editor = df.MeshEditor()
    editor.open(mesh, "tetrahedron", 3, 3)
    editor.init_vertices(len(vertices))
    editor.init_cells(len(cells))
    for i, v in enumerate(vertices):
        editor.add_vertex(i, coordinates[v])
    for c, cell in enumerate(cells):
        editor.add_cell(c, renumber[cell[:4]].astype(np.uintp))
    editor.close()

    V = df.VectorFunctionSpace(mesh, "Lagrange", 2)
    mu = E / (2 * (1 + NU))
    lam = E * NU / ((1 + NU) * (1 - 2 * NU))
    u, v = df.TrialFunction(V), df.TestFunction(V)

    def sigma(w):
        eps = df.sym(df.grad(w))
        return lam * df.tr(eps) * df.Identity(3) + 2 * mu * eps

    boundaries = df.MeshFunction("size_t", mesh, 2, 0)
    df.CompiledSubDomain("on_boundary && near(x[0], 2.0)").mark(boundaries, 1)
    ds = df.Measure("ds", domain=mesh, subdomain_data=boundaries)
    a = df.inner(sigma(u), df.sym(df.grad(v))) * df.dx
    L = df.dot(df.Constant(BODY_FORCE), v) * df.dx + df.dot(df.Constant(TRACTION), v) * ds(1)
    bc = df.DirichletBC(V, df.Constant((0.0, 0.0, 0.0)), "on_boundary && near(x[0], 0.0)")
    solution = df.Function(V)
    df.solve(a == L, solution, bc, solver_parameters={"linear_solver": "lu"})
    # The P2 dofs by their coordinates: the nodes of fe_solver's mesh.
    dof_xyz = V.tabulate_dof_coordinates().reshape(-1, 3)
    return dof_xyz, solution.vector().get_local(), V


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--build", help=argparse.SUPPRESS)  # deprecated: OBM_BUILD_DIR
    parser.add_argument("--out", metavar="DIR", default=os.path.join(obm_study.build_dir(), "fenics_comparison"),
                        help="where the scene and fe_solver's run go (default <build>/fenics_comparison)")
    parser.add_argument("--size", type=float, default=0.25, metavar="H", help="the mesh size (default 0.25)")
    args = obm_study.parse_args(parser, ())
    if args.build:
        print(f"{parser.prog}: deprecated: --build DIR; set OBM_BUILD_DIR={args.build}", file=sys.stderr)
        os.environ["OBM_BUILD_DIR"] = args.build

    coordinates, cells, u_fe = run_fe_solver(args.out, args.size)
    dof_xyz, values, V = solve_fenics(coordinates, cells)
    # Match each FEniCS dof's point to a fe_solver node (the same points to
    # round-off: vertices are copied, midpoints computed by both).
    scale = np.abs(coordinates).max()
    key = lambda xyz: tuple(np.round(xyz / scale * 1e9).astype(np.int64))
    node_of = {key(x): n for n, x in enumerate(coordinates)}
    u_fenics = np.zeros_like(u_fe)
    matched = np.zeros(len(coordinates), dtype=int)
    for component in range(3):
        for dof in V.sub(component).dofmap().dofs():
            n = node_of.get(key(dof_xyz[dof]))
            if n is None:
                sys.exit(f"compare_fenics: FEniCS dof at {dof_xyz[dof]} is no node of fe_solver's mesh")
            u_fenics[n, component] = values[dof]
            matched[n] += 1
    if not (matched == 3).all():
        sys.exit(f"compare_fenics: {np.count_nonzero(matched != 3)} of {len(matched)} nodes not matched once per component")
    difference = np.abs(u_fe - u_fenics).max() / np.abs(u_fe).max()
    print(f"compare_fenics: {len(cells)} P2 tetrahedra, {len(coordinates)} nodes; max |u| = {np.abs(u_fe).max():.6e}; "
          f"max |u_fe_solver - u_fenics| / max |u| = {difference:.3e} (limit {TOLERANCE:g})")
    sys.exit(0 if difference <= TOLERANCE else 1)


if __name__ == "__main__":
    main()
