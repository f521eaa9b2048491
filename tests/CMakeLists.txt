# Every tests/<concern>/<header>_test.cpp is one small program (small TUs: the machines have 2 cores).
# Also registered here: tests/compile_fail/<case>.cpp (must fail to compile with the expected text)
# and one self-containment check per public header (tests/headers/run.py). Both globs re-run at
# build time (CONFIGURE_DEPENDS), so new files are picked up without editing this file.
add_library(parallax_test_main OBJECT main.cpp)
target_link_libraries(parallax_test_main PUBLIC parallax::parallax)
find_path(PARALLAX_DOCTEST_INCLUDE_DIR doctest/doctest.h REQUIRED)
target_include_directories(parallax_test_main SYSTEM PUBLIC ${PARALLAX_DOCTEST_INCLUDE_DIR})
# PARALLAX_WORKSPACE_POISON: workspace scratch starts as NaN, so a layer reading it before writing fails.
target_compile_definitions(parallax_test_main PUBLIC DOCTEST_CONFIG_SUPER_FAST_ASSERTS PARALLAX_WORKSPACE_POISON
    PARALLAX_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
target_compile_options(parallax_test_main PUBLIC ${PARALLAX_TEST_WARNINGS} ${PARALLAX_TEST_OPT})

file(GLOB_RECURSE PARALLAX_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
list(FILTER PARALLAX_TEST_SOURCES EXCLUDE REGEX "/(consumers|compile_fail|headers|dist)/")
foreach(src ${PARALLAX_TEST_SOURCES})
    file(RELATIVE_PATH rel ${CMAKE_CURRENT_SOURCE_DIR} ${src})
    string(REGEX REPLACE "\\.cpp$" "" name ${rel})
    string(REPLACE "/" "_" name ${name})
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE parallax_test_main)
    add_test(NAME ${name} COMMAND ${name} WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
endforeach()

# dist/ under mpirun with 2 ranks (its own main: MPI starts before doctest), and a failing rank ending
# the job (tests/dist/abort_test.sh). OMPI_ALLOW_RUN_AS_ROOT*: CI runs as root, which Open MPI refuses
# unless told; --oversubscribe: 2 ranks may exceed the cores Open MPI counts.
if(TARGET parallax::mpi)
    add_executable(dist_mpi_test dist/mpi_test.cpp)
    target_link_libraries(dist_mpi_test PRIVATE parallax::mpi)
    target_include_directories(dist_mpi_test SYSTEM PRIVATE ${PARALLAX_DOCTEST_INCLUDE_DIR})
    target_compile_options(dist_mpi_test PRIVATE ${PARALLAX_TEST_WARNINGS} ${PARALLAX_TEST_OPT})
    add_test(NAME dist_mpi_test COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} 2 --oversubscribe $<TARGET_FILE:dist_mpi_test>)
    add_test(NAME dist_abort COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/dist/abort_test.sh ${MPIEXEC_EXECUTABLE} $<TARGET_FILE:dist_mpi_test>)
    set_tests_properties(dist_mpi_test dist_abort PROPERTIES TIMEOUT 120
        ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_rmaps_base_oversubscribe=1")
endif()

# The script-driven checks run the compiler directly, with the flags a consumer of parallax gets.
find_package(Python3 COMPONENTS Interpreter)
if(NOT Python3_Interpreter_FOUND)
    message(WARNING "parallax: python3 not found; compile-fail and header self-containment tests are skipped")
    return()
endif()
set(PARALLAX_CHECK_FLAGS -std=c++20 -I${PROJECT_SOURCE_DIR}/include -DEIGEN_DONT_PARALLELIZE ${PARALLAX_TEST_WARNINGS})
set(dep_dirs ${PARALLAX_XSIMD_INCLUDE_DIR} ${PARALLAX_STB_INCLUDE_DIR})
foreach(dep Eigen3::Eigen nlohmann_json::nlohmann_json)
    get_target_property(dirs ${dep} INTERFACE_INCLUDE_DIRECTORIES)
    if(dirs)
        list(APPEND dep_dirs ${dirs})
    endif()
endforeach()
list(REMOVE_DUPLICATES dep_dirs)
foreach(dir ${dep_dirs})
    # -isystem on a default directory (/usr/include) breaks libstdc++'s #include_next.
    if(NOT dir IN_LIST CMAKE_CXX_IMPLICIT_INCLUDE_DIRECTORIES)
        list(APPEND PARALLAX_CHECK_FLAGS -isystem ${dir})
    endif()
endforeach()

file(GLOB PARALLAX_COMPILE_FAIL_CASES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/compile_fail/*.cpp)
foreach(src ${PARALLAX_COMPILE_FAIL_CASES})
    get_filename_component(name ${src} NAME_WE)
    add_test(NAME compile_fail_${name}
        COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/compile_fail/run.py
                --cxx ${CMAKE_CXX_COMPILER} ${src} -- ${PARALLAX_CHECK_FLAGS})
endforeach()

if(PARALLAX_HEADER_CHECKS)
    file(GLOB_RECURSE PARALLAX_PUBLIC_HEADERS CONFIGURE_DEPENDS RELATIVE ${PROJECT_SOURCE_DIR}/include/parallax
        ${PROJECT_SOURCE_DIR}/include/parallax/*.hpp)
    list(FILTER PARALLAX_PUBLIC_HEADERS EXCLUDE REGEX "(^|/)detail/|^dist/")  # dist/ needs <mpi.h>: tests/dist/mpi_test.cpp includes it first
    foreach(header ${PARALLAX_PUBLIC_HEADERS})
        string(REGEX REPLACE "\\.hpp$" "" name ${header})
        string(REPLACE "/" "_" name ${name})
        add_test(NAME header_${name}
            COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/headers/run.py
                    --cxx ${CMAKE_CXX_COMPILER} --out ${CMAKE_CURRENT_BINARY_DIR}/headers -j 1 ${header}
                    -- ${PARALLAX_CHECK_FLAGS})
    endforeach()
endif()
