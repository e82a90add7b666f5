// Compact tension specimen C(T), ASTM E399 proportions, reduced thickness
// (paper §5.2.2). Units: mm. Origin on the load line (the line through the
// pin-hole centres), x towards the back edge, y across the crack line
// (y = 0), z through the thickness [0, B].
//   W   width from the load line to the back edge
//   overall width 1.25 W (front edge at x = -0.25 W), height 1.2 W
//   pin holes: diameter 0.25 W, centres (0, ±0.275 W)
//   notch: slot of width N from the front edge to x = a (a/W = 0.5)
// Physical groups: "top_hole", "bottom_hole" (pin-hole surfaces), "specimen".
// With cut = 1 the box [cut_x0, cut_x1] x [-cut_h, cut_h] x [0, B] around the
// crack tip is removed (the nonlocal region of a coupled run) and its faces
// form the physical surface "interface" (Γ_c).
// Override the constants from a scene ([fe.mesh] parameters = ["W = 40"]) or
// on the command line (gmsh -3 -setnumber W 40 ct_specimen.geo).
SetFactory("OpenCASCADE");
DefineConstant[
  W = {20.0, Name "Parameters/W"},   // load line to back edge
  B = {1.0, Name "Parameters/B"},    // thickness (reduced)
  a = {10.0, Name "Parameters/a"},   // notch end, from the load line
  N = {0.8, Name "Parameters/N"},    // notch width
  h = {1.0, Name "Parameters/h"},    // target mesh size
  cut = {0, Name "Parameters/cut"},
  cut_x0 = {5.0, Name "Parameters/cut_x0"},
  cut_x1 = {15.0, Name "Parameters/cut_x1"},
  cut_h = {4.0, Name "Parameters/cut_h"}
];
r = 0.125 * W;
yh = 0.275 * W;

Box(1) = {-0.25 * W, -0.6 * W, 0, 1.25 * W, 1.2 * W, B};
Cylinder(2) = {0, yh, 0, 0, 0, B, r};
Cylinder(3) = {0, -yh, 0, 0, 0, B, r};
Box(4) = {-0.25 * W, -0.5 * N, 0, 0.25 * W + a, N, B};
BooleanDifference(10) = { Volume{1}; Delete; }{ Volume{2, 3, 4}; Delete; };
body = 10;
e = 1e-3 * W;
If (cut)
  Box(20) = {cut_x0, -cut_h, 0, cut_x1 - cut_x0, 2 * cut_h, B};
  BooleanDifference(11) = { Volume{10}; Delete; }{ Volume{20}; Delete; };
  body = 11;
  interface() = Surface In BoundingBox{cut_x0 - e, -cut_h - e, -e, cut_x1 + e, cut_h + e, B + e};
  Physical Surface("interface") = {interface()};
EndIf

top() = Surface In BoundingBox{-r - e, yh - r - e, -e, r + e, yh + r + e, B + e};
bottom() = Surface In BoundingBox{-r - e, -yh - r - e, -e, r + e, -yh + r + e, B + e};
Physical Surface("top_hole") = {top()};
Physical Surface("bottom_hole") = {bottom()};
Physical Volume("specimen") = {body};

Mesh.MeshSizeMax = h;
Mesh.MeshSizeMin = 0.25 * h;
