// The FE side of configs/big_block.toml: the cube [-L/2, L/2]^3 without the
// cube [-a, a]^3 around the crack (the PD region's inner part); with
// cut = 0 the whole cube (configs/fe_big_block.toml). Units: mm.
// The hole's six faces are Γ_c; the PD points between them and the PD box's
// faces lie inside FE elements (the overlap).
// Physical groups: "interface" (the hole's faces), "top" (z = L/2),
// "bottom" (z = -L/2), "block" (the volume).
// Mesh size: h_near within d of the hole, growing to h_far over a further
// distance g. The far field of a block in uniaxial tension with a small
// interior crack is affine up to a decay of (crack size / distance)^3, which
// the quadratic elements carry with a few elements across the body.
// Override from a scene ([fe.mesh] parameters = ["a = 4"]) or on the command
// line (gmsh -3 -setnumber a 4 big_block_hole.geo).
SetFactory("OpenCASCADE");
DefineConstant[
  L = {60.0, Name "Parameters/L"},
  cut = {1, Name "Parameters/cut"},
  a = {3.5, Name "Parameters/a"},
  h_near = {1.0, Name "Parameters/h_near"},
  h_far = {15.0, Name "Parameters/h_far"},
  d = {3.0, Name "Parameters/d"},
  g = {20.0, Name "Parameters/g"}
];

Box(1) = {-0.5 * L, -0.5 * L, -0.5 * L, L, L, L};
body = 1;
e = 1e-3 * L;
If (cut)
  Box(2) = {-a, -a, -a, 2 * a, 2 * a, 2 * a};
  BooleanDifference(3) = { Volume{1}; Delete; }{ Volume{2}; Delete; };
  body = 3;
  interface() = Surface In BoundingBox{-a - e, -a - e, -a - e, a + e, a + e, a + e};
  Physical Surface("interface") = {interface()};
EndIf
top() = Surface In BoundingBox{-0.5 * L - e, -0.5 * L - e, 0.5 * L - e, 0.5 * L + e, 0.5 * L + e, 0.5 * L + e};
bottom() = Surface In BoundingBox{-0.5 * L - e, -0.5 * L - e, -0.5 * L - e, 0.5 * L + e, 0.5 * L + e, -0.5 * L + e};
Physical Surface("top") = {top()};
Physical Surface("bottom") = {bottom()};
Physical Volume("block") = {body};

Field[1] = Box;
Field[1].XMin = -a - d;
Field[1].XMax = a + d;
Field[1].YMin = -a - d;
Field[1].YMax = a + d;
Field[1].ZMin = -a - d;
Field[1].ZMax = a + d;
Field[1].VIn = h_near;
Field[1].VOut = h_far;
Field[1].Thickness = g;
Background Field = 1;
Mesh.MeshSizeExtendFromBoundary = 0;
Mesh.MeshSizeFromPoints = 0;
Mesh.MeshSizeFromCurvature = 0;
