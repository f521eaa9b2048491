// python/src/module.cpp: the extension module parallax._core. The package parallax/__init__.py
// re-exports it and adds the Gymnasium-style spaces (parallax/spaces.py).
#include "bindings.hpp"

#include "parallax/config.hpp"

PYBIND11_MODULE(_core, m)
{
    m.doc() = "parallax: the navigation simulator, stereo renderer and SGM of the parallax C++ toolkit";
    m.attr("__version__") = std::to_string(parallax::version_major) + "." + std::to_string(parallax::version_minor) + "." +
                            std::to_string(parallax::version_patch);
    // parallax::Error (a failed precondition, a bad config key) arrives in Python as parallax.Error,
    // a RuntimeError whose text names the component and the problem.
    pybind11::register_exception<parallax::Error>(m, "Error", PyExc_RuntimeError);
    parallax::python::bind_env(m);
    parallax::python::bind_vision(m);
}
