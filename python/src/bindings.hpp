// python/src/bindings.hpp: what the binding's translation units share (never installed, never
// included by the library). Each part of the module is its own TU so that `ninja -j2` compiles
// the environment and the vision bindings side by side.
#pragma once

#include <pybind11/pybind11.h>

namespace parallax::python {

void bind_env(pybind11::module_& m);     // env.cpp: NavEnv, VecEnv, the C++ timing loop of the bench
void bind_vision(pybind11::module_& m);  // vision.cpp: render_stereo, sgm, ThreadPool

}  // namespace parallax::python
