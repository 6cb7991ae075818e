// Curves and no surface: meshing in 2D leaves no 2D element.
Point(1) = {0, 0, 0};
Point(2) = {0.01, 0, 0};
Point(3) = {0.01, 0.01, 0};
Line(1) = {1, 2};
Line(2) = {2, 3};
