// A surface bounded by a curve loop that is not closed: Gmsh cannot mesh it.
Point(1) = {0, 0, 0};
Point(2) = {0.01, 0, 0};
Point(3) = {0.01, 0.01, 0};
Point(4) = {0, 0.01, 0};
Line(1) = {1, 2};
Line(2) = {2, 3};
Line(3) = {3, 4};
Curve Loop(1) = {1, 2, 3};
Plane Surface(1) = {1};
