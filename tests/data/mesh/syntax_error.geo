// Not a valid geometry script: Gmsh stops at line 4.
Point(1) = {0, 0, 0};
Point(2) = {1, 0, 0};
Line(1) = {1, 2;
