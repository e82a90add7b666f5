#!/usr/bin/env python3
"""Writes the corpus of malformed scenes and meshes in bad_inputs/, each a
mutation of bar_mm.toml (or a mesh file). The first line of every scene says what it tests; `# expect:` the text its error must contain;
`# via: run` when the error can only show at set-up (checked by `obm run`).
Re-run after editing; bad_inputs.sh runs the corpus. Expected texts are the
messages measured on this build, each read and judged to name the cause."""
import os, re, sys
here = os.path.dirname(os.path.abspath(__file__))
base = open(os.path.join(here, "bar_mm.toml")).read()
out = os.path.join(here, "bad_inputs")

def sub(old, new, text=None, count=1):
    text = base if text is None else text
    assert old in text, old
    return text.replace(old, new, count)

def drop_section(name, text=None):
    text = base if text is None else text
    pat = re.compile(r"^\[" + re.escape(name) + r"\]\n(?:(?!\[).*\n)*", re.M)
    assert pat.search(text), name
    return pat.sub("", text, count=1)

C = []  # (name, what, expect, text, via, known_bug, within, absent)
def case(name, what, expect, text, via="check", known_bug="", within=None, absent=None):
    """`expect`: a text, or several that must all be on one line of the output.
    `within`: a time limit in seconds below the corpus' 30 s; `absent`: a text
    the output must not hold (work that must not have started)."""
    C.append((name, what, (expect,) if isinstance(expect, str) else expect, text, via, known_bug, within, absent))

def at(needle):
    """The scene's file and the line of `needle` in it, as the programs print
    them ("SCENE:12"); resolved when the file is written."""
    return "SCENE:\x01" + needle + "\x02"

case("missing_scene_section", "no [scene] section", "SCENE: required section [scene] is missing", drop_section("scene"))
case("missing_pd_section", "coupled scene without [pd]", "SCENE: mode 'coupled' needs a [pd] section",
     base[:base.index("[pd]")] + base[base.index("[fe.mesh]"):])
case("missing_material", "no [material]", "SCENE: required section [material] is missing", drop_section("material"))
case("spacing_string", "wrong type: spacing is a string", at("spacing =") + ": pd.spacing: expected a number, found a string", sub("spacing = 0.5", 'spacing = "0.5"'))
case("horizon_array", "wrong type: horizon is an array", "pd.horizon: expected a number, found an array", sub("horizon = 1.0075", "horizon = [1.0075]"))
case("poisson_bool", "wrong type: Poisson ratio is a boolean", "material.poisson_ratio: expected a number, found a boolean", sub("poisson_ratio = 0.3", "poisson_ratio = true"))
case("evaluations_float", "wrong type: max_evaluations is a float", at("max_evaluations =") + ": coordinator.max_evaluations: expected an integer, found a number", sub("max_evaluations = 200", "max_evaluations = 2.5e2"))
case("spacing_nan", "NaN spacing", at("spacing =") + ": pd.spacing: must be finite", sub("spacing = 0.5", "spacing = nan"))
case("bulk_nan", "NaN bulk modulus", "material.bulk_modulus: must be finite", sub("bulk_modulus = 140e3", "bulk_modulus = nan"))
case("horizon_inf", "infinite horizon", "pd.horizon: must be finite", sub("horizon = 1.0075", "horizon = inf"))
case("box_nan", "NaN in a PD box corner", at("min = [-5.0, nan") + ": pd.boxes[0].min: element 1 must be finite", sub("min = [-5.0, -4.0, -2.0]", "min = [-5.0, nan, -2.0]"))
case("spacing_negative", "negative spacing", "pd.spacing: must be positive, found -0.5", sub("spacing = 0.5", "spacing = -0.5"))
case("horizon_negative", "negative horizon", "pd.horizon: must be positive, found -1", sub("horizon = 1.0075", "horizon = -1.0"))
case("bulk_negative", "negative bulk modulus", "material.bulk_modulus: must be positive, found -140000", sub("bulk_modulus = 140e3", "bulk_modulus = -140e3"))
case("poisson_half", "Poisson ratio 0.5 (incompressible: no bulk/shear pair)", "material.poisson_ratio: must lie in (-1, 0.5), found 0.5", sub("poisson_ratio = 0.3", "poisson_ratio = 0.5"))
case("pd_box_inverted", "PD box with min > max", "pd.boxes[0].max: must exceed min in every component", sub("max = [5.0, 4.0, 2.0]", "max = [-6.0, 4.0, 2.0]"))
case("fe_box_inverted", "FE box with min > max", at("max = [-20.0") + ": fe.mesh.box[0].max: every component must exceed min", sub("max = [-2.0, 4.0, 2.0]", "max = [-20.0, 4.0, 2.0]"))
case("fe_divisions_negative", "negative FE divisions", "fe.mesh.box[0].divisions: divisions must be positive integers", sub("divisions = [32, 16, 8]", "divisions = [32, -16, 8]"))
case("overlap_empty", "overlap selects no point", ("pd.overlap[0].where", "this overlap selects no point of the body"), sub('where = "abs(x) > 2"', 'where = "abs(x) > 100"'))
case("overlap_missing", "coupled scene without overlap", "pd.overlap: coupled mode needs an overlap",
     re.sub(r"\[\[pd\.overlap\]\]\nwhere = .*\n", "", base))
case("control_empty", "empty PD control region", ("pd.regions[", "this control region selects no point of the body"), sub('where = "abs(x) >= 3.5"', 'where = "abs(x) >= 100"'))
case("fe_control_empty", "FE control Gamma_c selects no node", "fe.control.where: selects no mesh nodes", sub("where = { x = [-2.0, 2.0] }", "where = { x = [-2.3, 2.3] }"))
case("no_bonds", "horizon below the spacing: points without bonds", "pd.horizon: must be at least the spacing h = 0.5", sub("horizon = 1.0075", "horizon = 0.4"))
case("pd_memory", "spacing 1e-4 mm: ~1e13 points, must be refused before allocating", ("pd.spacing: about", "(limit memory_limit_gib = 16)"), sub("spacing = 0.5", "spacing = 1e-4"))
case("fe_memory", "1e15 FE cells, must be refused before meshing", ("fe.mesh.box: about", "hex elements would be generated (limit 5.00e+06)"), sub("divisions = [32, 16, 8]", "divisions = [100000, 100000, 100000]", count=2), via="check")
case("pd_unknown_key", "misspelt PD key", ("pd.spacing: required key is missing", "the table has 'spacng': a misspelling of 'spacing'?"), sub("spacing = 0.5", "spacng = 0.5"))
case("pd_extra_key", "unknown PD key", "pd.smoothing: unknown key", sub("spacing = 0.5", "spacing = 0.5\nsmoothing = 1"))
case("unknown_section", "misspelt section", at("[materail]") + ": materail: unknown section (known: scene, material,", sub("[material]", "[materail]"))
case("syntax_error", "TOML syntax error (unterminated string)", at('name = "bar_mm') + ": syntax error: Error while parsing string", sub('name = "bar_mm"', 'name = "bar_mm'))
case("empty_file", "empty scene file", "SCENE: required section [scene] is missing", "")
case("dirichlet_expression", "Dirichlet value does not parse", at("0.05 * x /") + ":21: fe.dirichlet[0].value[0]: '0.05 * x /' is not a valid expression: Unexpected end of expression", sub('value = ["0.05 * x / 18"]', 'value = ["0.05 * x /"]'))
case("dirichlet_no_node", "Dirichlet region matches no node", at("where = { x = [-19.0, 19.0] }") + ": fe.dirichlet[0].where: selects no mesh nodes", sub("where = { x = [-18.0, 18.0] }", "where = { x = [-19.0, 19.0] }"))
case("drop_probability", "bus drop probability 0.95", "bus.drop_probability: must be below 0.9", sub("retry_interval = 0.5", "retry_interval = 0.5\ndrop_probability = 0.95"))
case("fe_mesh_missing", "FE mesh file that does not exist", ("fe.mesh.file: mesh file", "missing_mesh.msh' does not exist"),
     re.sub(r"\[fe\.mesh\]\nelement = \"hex\"\n", '[fe.mesh]\nfile = "missing_mesh.msh"\n', re.sub(r"\[\[fe\.mesh\.box\]\]\n(?:(?!\[).*\n)*", "", base)))
case("fe_mesh_garbage", "FE .msh file of garbage", ("fe.mesh.file:", "garbage.msh': does not begin with $MeshFormat (not a gmsh MSH file)"),
     re.sub(r"\[fe\.mesh\]\nelement = \"hex\"\n", '[fe.mesh]\nfile = "garbage.msh"\n', re.sub(r"\[\[fe\.mesh\.box\]\]\n(?:(?!\[).*\n)*", "", base)))
case("fe_geo_broken", "FE .geo with a syntax error", ("fe.mesh.file: gmsh failed on", "broken.geo', line 2: syntax error"),
     re.sub(r"\[fe\.mesh\]\nelement = \"hex\"\n", '[fe.mesh]\nfile = "broken.geo"\n', re.sub(r"\[\[fe\.mesh\.box\]\]\n(?:(?!\[).*\n)*", "", base)))
case("fe_mesh_truncated", "FE .msh file cut in the middle", ("fe.mesh.file: gmsh failed on", "truncated.msh: Error: Could not read nodes"),
     re.sub(r"\[fe\.mesh\]\nelement = \"hex\"\n", '[fe.mesh]\nfile = "truncated.msh"\n', re.sub(r"\[\[fe\.mesh\.box\]\]\n(?:(?!\[).*\n)*", "", base)))
case("overlap_outside_mesh", "PD overlap points outside the FE mesh (FE starts at |x| = 3)", "overlap points lie outside the FE mesh",
     sub("min = [2.0, -4.0, -2.0]", "min = [3.0, -4.0, -2.0]", sub("max = [-2.0, 4.0, 2.0]", "max = [-3.0, 4.0, 2.0]")).replace("where = { x = [-2.0, 2.0] }", "where = { x = [-3.0, 3.0] }"), via="run")
case("overlap_in_control_only", "overlap only inside eta_c (one layer, |x| = 4.75): J = 0 for any FE solution", "every overlap point lies in η_c",
     sub('where = "abs(x) > 2"', 'where = "abs(x) > 4.5"'))
case("overlap_thin", "overlap one lattice layer of free points (|x| = 2.25): fewer values than controls", "the optimum is not unique",
     sub('where = "abs(x) > 2"', 'where = "abs(x) > 2 && abs(x) < 2.5"'), via="run")
case("regularization_negative", "negative Tikhonov weight", "coordinator.regularization: must be a finite number, not negative",
     sub("max_evaluations = 200", "max_evaluations = 200\nregularization = -1e-7"))
case("regularization_nan", "NaN Tikhonov weight", "coordinator.regularization: must be finite",
     sub("max_evaluations = 200", "max_evaluations = 200\nregularization = nan"))
case("start_unknown", "unknown start", "coordinator.start: 'schwarz' is not one of: auto, substitution, zero",
     sub("max_evaluations = 200", 'max_evaluations = 200\nstart = "schwarz"'))
case("substitution_outside", "PD body (y >= -3) does not cover the FE control nodes at y = -4: the substitution start cannot evaluate there",
     "is outside the PD body", sub("min = [-5.0, -4.0, -2.0]", "min = [-5.0, -3.0, -2.0]"), via="run")
case("spacing_not_dividing", "PD spacing 0.3 does not divide the 10 mm box: the lattice would not end on its faces",
     "pd.spacing: does not divide the extent of pd.boxes in x", sub("spacing = 0.5", "spacing = 0.3"))
case("lattice_fft_memory", "lattice_fft on 1250 x 1000 x 500 cells: FFT grids of tens of GiB, refused before allocating",
     "x 500 cells (FFT grids", sub("spacing = 0.5", 'spacing = 8e-3\nsolver = "lattice_fft"'))
case("lattice_fft_grid_too_large", "lattice_fft on 5000 x 4000 x 2000 cells: an FFT grid beyond 2^32 cells",
     "needs an FFT grid of 4e+10 cells, more than 2³²", sub("spacing = 0.5", 'spacing = 2e-3\nsolver = "lattice_fft"'))
case("units_nonsense", "units that are no system of units", at("units =") +
     ": scene.units: 'furlongs, fortnights' is not a known system of units (known: \"m, Pa\", \"mm, MPa\", \"mm, GPa\")",
     sub('units = "mm, MPa"', 'units = "furlongs, fortnights"'))
case("exact_typo", "misspelt key in [exact], the section both solvers read in part",
     at("body_forse") + ': exact.body_forse: unknown key (known: "u", "body_force")',
     sub("[coordinator]", '[exact]\nbody_forse = ["0", "0", "0"]\n\n[coordinator]'))
case("exact_expression", "[exact] u does not parse", at('u = ["x *"') + ":10: exact.u[0]: 'x *' is not a valid expression: Unexpected end of expression",
     sub("[coordinator]", '[exact]\nu = ["x *", "0", "0"]\n\n[coordinator]'))
case("pd_where_expression", "PD region selector does not parse", at('where = "abs(x) >= "') +
     ":20: pd.regions[0].where: 'abs(x) >= ' is not a valid expression: Unexpected end of expression",
     sub('where = "abs(x) >= 3.5"', 'where = "abs(x) >= "'))
case("pd_force_where_expression", "PD force_where (used only after the solve) does not parse",
     at('force_where =') + ":19: pd.force_where: 'x >' is not a valid expression: Unexpected end of expression",
     sub("spacing = 0.5", 'spacing = 0.5\nforce_where = "x >"'))
case("fe_traction_unknown_name", "FE traction uses a name that is no variable or constant",
     at('value = ["sigma"') + ":11: fe.traction[0].value[0]: 'sigma' is not a valid expression: unknown name 'sigma' (names: x, y, z, E, G, K, lambda, mu, nu",
     base + '\n[[fe.traction]]\nwhere = { x = 18.0 }\nvalue = ["sigma", "0", "0"]\n')
case("fe_expression_before_meshing", "Dirichlet value does not parse, on a mesh of 1e6 hexahedra (about 40 s to mesh): refused before meshing",
     at("0.05 * x /") + ":21: fe.dirichlet[0].value[0]: '0.05 * x /' is not a valid expression",
     sub('value = ["0.05 * x / 18"]', 'value = ["0.05 * x /"]', sub("divisions = [32, 16, 8]", "divisions = [160, 80, 40]", count=2)),
     within=10, absent="fe_solver: mesh:")
for f in os.listdir(out):
    if f.endswith(".toml"):
        os.remove(os.path.join(out, f))
for i, (name, what, expects, text, via, known_bug, within, absent) in enumerate(C, 1):
    header = [f"# bad input: {what}"] + [f"# expect: {e}" for e in expects]
    if via != "check":
        header.append(f"# via: {via}")
    if known_bug:
        header.append(f"# known-bug: {known_bug}")
    if within:
        header.append(f"# within: {within}")
    if absent:
        header.append(f"# absent: {absent}")
    def line_of(match):
        assert text.count(match.group(1)) == 1, (name, match.group(1))
        return str(len(header) + text[:text.index(match.group(1))].count("\n") + 1)
    header = [re.sub("\x01(.*?)\x02", line_of, h) for h in header]
    with open(os.path.join(out, f"{i:02d}_{name}.toml"), "w") as f:
        f.write("\n".join(header) + "\n" + text)
# Meshes: garbage, and a valid-looking header cut short.
open(os.path.join(out, "garbage.msh"), "w").write("this is not a mesh\n\x01\x02 $Nodes 12 banana\n")
open(os.path.join(out, "truncated.msh"), "w").write("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\n1 8 1 8\n3 1 0 8\n1\n2\n3\n")
open(os.path.join(out, "broken.geo"), "w").write('SetFactory("OpenCASCADE");\nBox(1) = {0, 0, 0, 1, 1;\n')
print(f"{len(C)} scenes and 3 mesh files written to {out}")
