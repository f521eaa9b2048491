cmake_minimum_required(VERSION 3.20)
project(parallax VERSION 0.1.0 DESCRIPTION "Header-only C++20 toolkit for vision-based drone navigation" LANGUAGES CXX)

# Header-only: the library is an INTERFACE target; tests, examples and benches are opt-in programs.
option(PARALLAX_BUILD_TESTS "Build the doctest suite" ${PROJECT_IS_TOP_LEVEL})
option(PARALLAX_BUILD_EXAMPLES "Build the example programs" ${PROJECT_IS_TOP_LEVEL})
option(PARALLAX_BUILD_BENCH "Build the benchmarks" ${PROJECT_IS_TOP_LEVEL})
option(PARALLAX_HEADER_CHECKS "Register one self-containment test per public header (tests/headers/run.py)" ON)
option(PARALLAX_NATIVE "Build examples and benches with -march=native" ON)
option(PARALLAX_WERROR "Treat warnings in parallax's own tests, examples and benches as errors (scripts/test.sh turns it on)" OFF)
# -O1 compiles the test TUs ~20% faster than -O2 with GCC 12 and still runs the grad checks quickly;
# the CI machine has 2 cores, so compile time is the budget that matters.
set(PARALLAX_TEST_OPT "-O1" CACHE STRING "Optimisation flag for the test programs")

# ccache speeds up rebuilds when it is installed; it is never required.
if(PROJECT_IS_TOP_LEVEL AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
    find_program(PARALLAX_CCACHE ccache)
    if(PARALLAX_CCACHE)
        set(CMAKE_CXX_COMPILER_LAUNCHER ${PARALLAX_CCACHE})
    endif()
endif()

find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
# Debian's xsimd 8.1 CMake target names a nonexistent 'xtl' library, so xsimd is found as headers.
find_path(PARALLAX_XSIMD_INCLUDE_DIR xsimd/xsimd.hpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_path(PARALLAX_STB_INCLUDE_DIR stb_image.h PATH_SUFFIXES stb REQUIRED)

include(GNUInstallDirs)  # before the targets: INSTALL_INTERFACE below uses CMAKE_INSTALL_INCLUDEDIR
add_library(parallax INTERFACE)
add_library(parallax::parallax ALIAS parallax)
target_include_directories(parallax INTERFACE
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_include_directories(parallax SYSTEM INTERFACE $<BUILD_INTERFACE:${PARALLAX_STB_INCLUDE_DIR}> $<BUILD_INTERFACE:${PARALLAX_XSIMD_INCLUDE_DIR}>)
target_compile_features(parallax INTERFACE cxx_std_20)
# Eigen must not start threads of its own: parallax cuts work across its own pool.
target_compile_definitions(parallax INTERFACE EIGEN_DONT_PARALLELIZE)
target_link_libraries(parallax INTERFACE Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads)

# dist/ (parallax/dist/mpi.hpp) wraps MPI's C API; a program that includes it links parallax::mpi.
# Only the C library: MPI_CXX_SKIP_MPICXX keeps Open MPI's deprecated C++ bindings out.
set(MPI_CXX_SKIP_MPICXX ON)
find_package(MPI QUIET COMPONENTS CXX)
option(PARALLAX_WITH_MPI "Provide the parallax::mpi target (dist/) and build its tests" ${MPI_CXX_FOUND})
if(PARALLAX_WITH_MPI)
    if(NOT MPI_CXX_FOUND)
        message(FATAL_ERROR "parallax: PARALLAX_WITH_MPI is ON but no MPI was found; install libopenmpi-dev and openmpi-bin "
                            "(scripts/install_deps.sh does), or pass -DPARALLAX_WITH_MPI=OFF")
    endif()
    add_library(parallax_mpi INTERFACE)
    add_library(parallax::mpi ALIAS parallax_mpi)
    target_link_libraries(parallax_mpi INTERFACE parallax MPI::MPI_CXX)
    configure_file(cmake/parallax-mpi.pc.in ${CMAKE_CURRENT_BINARY_DIR}/parallax-mpi.pc @ONLY)
    install(FILES ${CMAKE_CURRENT_BINARY_DIR}/parallax-mpi.pc DESTINATION ${CMAKE_INSTALL_DATADIR}/pkgconfig)
endif()

include(CMakePackageConfigHelpers)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS parallax EXPORT parallaxTargets)
install(EXPORT parallaxTargets NAMESPACE parallax:: DESTINATION ${CMAKE_INSTALL_DATADIR}/cmake/parallax)
configure_package_config_file(cmake/parallaxConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/parallaxConfig.cmake
    INSTALL_DESTINATION ${CMAKE_INSTALL_DATADIR}/cmake/parallax)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/parallaxConfigVersion.cmake COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/parallaxConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/parallaxConfigVersion.cmake
    DESTINATION ${CMAKE_INSTALL_DATADIR}/cmake/parallax)
configure_file(cmake/parallax.pc.in ${CMAKE_CURRENT_BINARY_DIR}/parallax.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/parallax.pc DESTINATION ${CMAKE_INSTALL_DATADIR}/pkgconfig)

set(PARALLAX_WARNINGS -Wall -Wextra)
# -Werror only where the code is ours alone: the tests (portable flags, -O1). Examples and benches
# are built with -march=native, where GCC 12 warns inside its own AVX-512 intrinsics (below).
set(PARALLAX_TEST_WARNINGS ${PARALLAX_WARNINGS})
if(PARALLAX_WERROR)
    list(APPEND PARALLAX_TEST_WARNINGS -Werror)
endif()
# The examples', benches' and Python module's optimisation. scripts/test.sh builds them at -O1 without
# -march=native: there they are compiled to be tested, not timed, and -O3 doubles their compile time
# (over half of CI's GCC build).
set(PARALLAX_FAST_OPT -O3 CACHE STRING "Optimisation flag of the examples, benches and Python module")
set(PARALLAX_FAST_FLAGS ${PARALLAX_FAST_OPT})
if(PARALLAX_NATIVE)
    list(APPEND PARALLAX_FAST_FLAGS -march=native)
    # GCC 12's avx512fintrin.h initialises its "undefined" vectors from themselves, so every Eigen
    # GEMM inlined with AVX-512 floods -Wmaybe-uninitialized (GCC PR 105593, fixed in GCC 13).
    if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
        list(APPEND PARALLAX_FAST_FLAGS -Wno-maybe-uninitialized)
    endif()
endif()

if(PARALLAX_BUILD_TESTS)
    enable_testing()
    add_subdirectory(tests)
endif()
if(PARALLAX_BUILD_EXAMPLES)
    add_subdirectory(examples)
endif()
if(PARALLAX_BUILD_BENCH)
    add_subdirectory(bench)
endif()

# The Python binding (python/): on by default when pybind11 (Debian: pybind11-dev, python3-dev) is
# found. Pick the interpreter with -DPython_EXECUTABLE=/usr/bin/python3 when several are on PATH.
# As a subproject parallax builds no module unless asked, even when the parent found pybind11.
set(PARALLAX_PYTHON_DEFAULT OFF)
if(PROJECT_IS_TOP_LEVEL OR PARALLAX_BUILD_PYTHON)
    set(PYBIND11_FINDPYTHON ON)
    find_package(pybind11 2.6 CONFIG QUIET)
    if(PROJECT_IS_TOP_LEVEL AND pybind11_FOUND)
        set(PARALLAX_PYTHON_DEFAULT ON)
    endif()
endif()
option(PARALLAX_BUILD_PYTHON "Build the Python module parallax (python/, pybind11)" ${PARALLAX_PYTHON_DEFAULT})
if(PARALLAX_BUILD_PYTHON)
    if(NOT pybind11_FOUND)
        message(FATAL_ERROR "parallax: PARALLAX_BUILD_PYTHON is ON but pybind11 was not found; "
                            "install pybind11-dev and python3-dev (scripts/install_deps.sh does), or pass -DPARALLAX_BUILD_PYTHON=OFF")
    endif()
    add_subdirectory(python)
endif()
