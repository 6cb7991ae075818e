// Compact-tension specimen C(T) in the proportions of ASTM E399 (Annex A4): width W = 50 mm from
// the load line to the back edge, overall 1.25 W x 1.2 W, two pin holes of diameter 0.25 W at
// +-0.275 W from the crack line on the load line, a machined notch of width 1.5 mm from the front
// edge to 0.45 W (the fatigue pre-crack that E399 grows from it to a = 0.5 W is the experiment
// file's [[crack]]). Coordinates in metres; the load line at x = 0, the crack line at y = 0.
// Physical groups: surface "body"; curves "pin_top", "pin_bottom" (the holes), "notch" (the slot's
// faces and tip), "back" (the edge opposite the notch).
SetFactory("OpenCASCADE");
W = 0.050;        // width [m]
a = 0.45 * W;     // machined notch length from the load line [m]
b = 0.0015;       // notch width [m]
r = 0.125 * W;    // pin-hole radius [m]
e = 0.275 * W;    // pin-hole centre above and below the crack line [m]
h = 0.001;        // element size [m]

Rectangle(1) = {-0.25 * W, -0.6 * W, 0, 1.25 * W, 1.2 * W};
Disk(2) = {0, e, 0, r};
Disk(3) = {0, -e, 0, r};
Rectangle(4) = {-0.25 * W, -b / 2, 0, 0.25 * W + a, b};
body() = BooleanDifference{ Surface{1}; Delete; }{ Surface{2, 3, 4}; Delete; };

t = 1e-6;
pin_top() = Curve In BoundingBox{-r - t, e - r - t, -t, r + t, e + r + t, t};
pin_bottom() = Curve In BoundingBox{-r - t, -e - r - t, -t, r + t, -e + r + t, t};
notch() = Curve In BoundingBox{-0.25 * W - t, -b / 2 - t, -t, a + t, b / 2 + t, t};
back() = Curve In BoundingBox{W - t, -0.6 * W - t, -t, W + t, 0.6 * W + t, t};
Physical Surface("body") = body();
Physical Curve("pin_top") = pin_top();
Physical Curve("pin_bottom") = pin_bottom();
Physical Curve("notch") = notch();
Physical Curve("back") = back();

Mesh.MeshSizeMin = h;
Mesh.MeshSizeMax = h;
