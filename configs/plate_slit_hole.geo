// Plate with a central slit, the FE side of configs/plate_slit.toml. Units: mm.
// The plate [-W/2, W/2] x [-H/2, H/2] x [0, B]; the slit itself is not in this
// mesh: it lies inside the PD region, where a bond filter cuts it.
// With cut = 1 the box [-hx, hx] x [-hy, hy] x [0, B] around the slit is
// removed. The hole is smaller than the PD box of the scene: the PD points
// between the hole's faces and the PD box's faces lie inside FE elements (the
// overlap), and the hole's four faces are Γ_c.
// Physical groups: "interface" (the hole's faces, Γ_c), "top" (y = H/2),
// "bottom" (y = -H/2), "plate" (the volume).
// Mesh size: h_near within d of the hole (the overlap and its surroundings),
// growing to h_far away from it.
// Override the constants from a scene ([fe.mesh] parameters = ["hx = 8"]) or
// on the command line (gmsh -3 -setnumber hx 8 plate_slit_hole.geo).
SetFactory("OpenCASCADE");
DefineConstant[
  W = {40.0, Name "Parameters/W"},
  H = {40.0, Name "Parameters/H"},
  B = {2.0, Name "Parameters/B"},
  cut = {1, Name "Parameters/cut"},
  hx = {7.0, Name "Parameters/hx"},
  hy = {3.0, Name "Parameters/hy"},
  h_near = {0.5, Name "Parameters/h_near"},
  h_far = {1.0, Name "Parameters/h_far"},
  d = {4.0, Name "Parameters/d"}
];

Box(1) = {-0.5 * W, -0.5 * H, 0, W, H, B};
body = 1;
e = 1e-3 * W;
If (cut)
  Box(2) = {-hx, -hy, 0, 2 * hx, 2 * hy, B};
  BooleanDifference(3) = { Volume{1}; Delete; }{ Volume{2}; Delete; };
  body = 3;
  interface() = Surface In BoundingBox{-hx - e, -hy - e, -e, hx + e, hy + e, B + e};
  Physical Surface("interface") = {interface()};
EndIf

top() = Surface In BoundingBox{-0.5 * W - e, 0.5 * H - e, -e, 0.5 * W + e, 0.5 * H + e, B + e};
bottom() = Surface In BoundingBox{-0.5 * W - e, -0.5 * H - e, -e, 0.5 * W + e, -0.5 * H + e, B + e};
Physical Surface("top") = {top()};
Physical Surface("bottom") = {bottom()};
Physical Volume("plate") = {body};

Field[1] = Box;
Field[1].XMin = -hx - d;
Field[1].XMax = hx + d;
Field[1].YMin = -hy - d;
Field[1].YMax = hy + d;
Field[1].ZMin = -1;
Field[1].ZMax = B + 1;
Field[1].VIn = h_near;
Field[1].VOut = h_far;
Field[1].Thickness = 2 * d;
Background Field = 1;
Mesh.MeshSizeExtendFromBoundary = 0;
Mesh.MeshSizeFromPoints = 0;
Mesh.MeshSizeFromCurvature = 0;
