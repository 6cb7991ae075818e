// A disk of radius 10 mm (OpenCASCADE kernel), triangles of about 1 mm.
SetFactory("OpenCASCADE");
R = 0.010;
Disk(1) = {0, 0, 0, R};
Physical Surface("disk") = {1};
Physical Curve("rim") = {1};
Mesh.MeshSizeMin = 0.001;
Mesh.MeshSizeMax = 0.001;
