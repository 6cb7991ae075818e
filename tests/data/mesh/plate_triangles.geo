// An 80 x 40 mm rectangle meshed with unstructured triangles of about 1 mm (built-in kernel,
// Gmsh's default 2D algorithm): the plane-wave and point-file checks of test_mesh_body.
L = 0.080;
W = 0.040;
h = 0.001;
Point(1) = {0, 0, 0, h};
Point(2) = {L, 0, 0, h};
Point(3) = {L, W, 0, h};
Point(4) = {0, W, 0, h};
Line(1) = {1, 2};
Line(2) = {2, 3};
Line(3) = {3, 4};
Line(4) = {4, 1};
Curve Loop(1) = {1, 2, 3, 4};
Plane Surface(1) = {1};
Physical Surface("body") = {1};
Physical Curve("bottom") = {1};
Physical Curve("top") = {3};
