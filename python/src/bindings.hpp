// The pdlab Python module (_pdlab, wrapped by the pure-Python package pdlab): the pieces each
// binding file defines, and what they share.
#pragma once
#include <string>
#include <vector>

#include <pybind11/pybind11.h>

namespace pdlab::py {

namespace pyb = pybind11;

void bind_experiment(pyb::module_& m);  // experiment.cpp: load, check, run
void bind_sweep(pyb::module_& m);       // sweep.cpp: studies run in this process
void bind_plugins(pyb::module_& m);     // plugins.cpp: gradient laws and bond rules in Python

// The file of this module (_pdlab*.so), for a study's code fingerprint.
std::string module_file();

}  // namespace pdlab::py
