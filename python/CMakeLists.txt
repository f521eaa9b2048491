# The Python module `parallax` (pybind11): a package folder in the build tree,
#   <build>/python/parallax/{__init__.py, spaces.py, _core.<abi>.so}
# so `PYTHONPATH=<build>/python python3 -c "import parallax"` works without installing. Built with
# the examples' flags (-O3, -march=native when PARALLAX_NATIVE): it is a program's hot loop.
set(PARALLAX_PYTHON_DIR ${CMAKE_CURRENT_BINARY_DIR}/parallax)
# NO_EXTRAS: no -flto, which would move all code generation into one serial link step.
pybind11_add_module(parallax_python MODULE NO_EXTRAS src/module.cpp src/env.cpp src/vision.cpp)
target_link_libraries(parallax_python PRIVATE parallax::parallax)
target_compile_options(parallax_python PRIVATE ${PARALLAX_WARNINGS} ${PARALLAX_FAST_FLAGS})
set_target_properties(parallax_python PROPERTIES OUTPUT_NAME _core LIBRARY_OUTPUT_DIRECTORY ${PARALLAX_PYTHON_DIR})

# The pure-Python part of the package, copied next to the extension whenever it changes.
set(PARALLAX_PYTHON_SOURCES __init__.py spaces.py)
foreach(f ${PARALLAX_PYTHON_SOURCES})
    add_custom_command(OUTPUT ${PARALLAX_PYTHON_DIR}/${f}
        COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/parallax/${f} ${PARALLAX_PYTHON_DIR}/${f}
        DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/parallax/${f})
    list(APPEND PARALLAX_PYTHON_COPIES ${PARALLAX_PYTHON_DIR}/${f})
endforeach()
add_custom_target(parallax_python_package ALL DEPENDS ${PARALLAX_PYTHON_COPIES})
add_dependencies(parallax_python parallax_python_package)

# The tests' reference: the C++ env driven straight from C++ (python/tests/reference_trajectory.cpp),
# built with the module's flags so both run the same arithmetic.
add_executable(parallax_python_reference tests/reference_trajectory.cpp)
target_link_libraries(parallax_python_reference PRIVATE parallax::parallax)
target_compile_options(parallax_python_reference PRIVATE ${PARALLAX_WARNINGS} ${PARALLAX_FAST_FLAGS})
