#pragma once
// The library's math as vectorised Python functions: paths, the velocity profile, formation offsets,
// the UWB fix and its Cramér–Rao bound, Kanayama's tracking law.
#include <pybind11/pybind11.h>

namespace formation::python {

void add_building_blocks(pybind11::module_& module);

}  // namespace formation::python
