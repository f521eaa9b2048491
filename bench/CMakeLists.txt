# Every bench/<concern>/<name>_bench.cpp is one program, built with native optimisation.
# Baselines are optional: OpenBLAS and OpenCV when installed (PyTorch runs from the bench scripts).
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
    pkg_check_modules(PARALLAX_OPENBLAS QUIET IMPORTED_TARGET openblas)
endif()
file(GLOB_RECURSE PARALLAX_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
foreach(src ${PARALLAX_BENCH_SOURCES})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE parallax::parallax)
    target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_options(${name} PRIVATE ${PARALLAX_WARNINGS} ${PARALLAX_FAST_FLAGS})
    if(PARALLAX_OPENBLAS_FOUND)
        target_link_libraries(${name} PRIVATE PkgConfig::PARALLAX_OPENBLAS)
        target_compile_definitions(${name} PRIVATE PARALLAX_HAVE_OPENBLAS=1)
    endif()
endforeach()

# OpenCV's StereoSGBM is bench/stereo's baseline; sgm_bench finds its headers with __has_include.
if(PkgConfig_FOUND)
    pkg_check_modules(PARALLAX_OPENCV QUIET IMPORTED_TARGET opencv4)
endif()
if(PARALLAX_OPENCV_FOUND AND TARGET sgm_bench)
    target_link_libraries(sgm_bench PRIVATE PkgConfig::PARALLAX_OPENCV)
endif()

# Each bench answers --help with its usage (exit 0).
if(PARALLAX_BUILD_TESTS)
    find_package(Python3 COMPONENTS Interpreter QUIET)
    if(Python3_Interpreter_FOUND)
        foreach(src ${PARALLAX_BENCH_SOURCES})
            get_filename_component(name ${src} NAME_WE)
            add_test(NAME help_${name} COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tests/help/run.py bench $<TARGET_FILE:${name}>
                WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
        endforeach()
    endif()
endif()
