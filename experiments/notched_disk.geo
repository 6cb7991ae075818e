// Centrally cracked (notched) Brazilian disk: a disk of radius R with a central slot of length
// 2a and width b, inclined at beta to the x axis, compressed along y between two short arcs at
// the poles (the load arcs, +-5 degrees about each pole). Built-in kernel; coordinates in
// metres, the disk's centre at the origin. Physical groups: surface "body"; curves "load_top",
// "load_bottom" (the pole arcs), "rim" (the rest of the circle), "notch" (the slot's four sides).
R = 0.040;             // disk radius [m]
a = 0.008;             // half length of the machined slot [m] (its sharp cracks, to 10 mm, are the experiment file's)
b = 0.001;             // notch width [m]
beta = 30 * Pi / 180;  // notch inclination [rad]
w = 5 * Pi / 180;      // half-angle of each load arc [rad]
h = 0.001;             // element size [m]

Point(1) = {0, 0, 0, h};
Point(2) = {R * Sin(w), R * Cos(w), 0, h};
Point(3) = {-R * Sin(w), R * Cos(w), 0, h};
Point(4) = {-R * Sin(w), -R * Cos(w), 0, h};
Point(5) = {R * Sin(w), -R * Cos(w), 0, h};
Circle(1) = {2, 1, 3};  // load_top
Circle(2) = {3, 1, 4};  // rim, left
Circle(3) = {4, 1, 5};  // load_bottom
Circle(4) = {5, 1, 2};  // rim, right
// The slot's corners: (+-a, +-b/2) rotated by beta.
c = Cos(beta);
s = Sin(beta);
Point(6) = {a * c - b / 2 * s, a * s + b / 2 * c, 0, h};
Point(7) = {-a * c - b / 2 * s, -a * s + b / 2 * c, 0, h};
Point(8) = {-a * c + b / 2 * s, -a * s - b / 2 * c, 0, h};
Point(9) = {a * c + b / 2 * s, a * s - b / 2 * c, 0, h};
Line(5) = {6, 7};
Line(6) = {7, 8};
Line(7) = {8, 9};
Line(8) = {9, 6};
Curve Loop(1) = {1, 2, 3, 4};
Curve Loop(2) = {5, 6, 7, 8};
Plane Surface(1) = {1, 2};
Physical Surface("body") = {1};
Physical Curve("load_top") = {1};
Physical Curve("load_bottom") = {3};
Physical Curve("rim") = {2, 4};
Physical Curve("notch") = {5, 6, 7, 8};
