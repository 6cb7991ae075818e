// A 20 x 10 mm rectangle meshed as 20 x 10 squares of 1 mm (built-in kernel; a point extruded
// into the bottom edge in 20 layers, the edge into the rectangle in 10 recombined layers, which
// places the nodes at k/n of the edge to round-off): the lattice rectangle of dx = 1 mm, one
// element per lattice cell.
L = 0.020;
W = 0.010;
Point(1) = {0, 0, 0};
bottom[] = Extrude{L, 0, 0}{ Point{1}; Layers{20}; };
body[] = Extrude{0, W, 0}{ Curve{bottom[1]}; Layers{10}; Recombine; };
Physical Surface("body") = {body[1]};
Physical Curve("bottom") = {bottom[1]};
Physical Curve("top") = {body[0]};
Physical Curve("right") = {body[2]};
Physical Curve("left") = {body[3]};
