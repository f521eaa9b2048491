# Every tests/<concern>/<header>_test.cpp is one small program (small TUs: the machines have 2 cores).
add_library(parallax_test_main OBJECT main.cpp)
target_link_libraries(parallax_test_main PUBLIC parallax::parallax)
find_path(PARALLAX_DOCTEST_INCLUDE_DIR doctest/doctest.h REQUIRED)
target_include_directories(parallax_test_main PUBLIC ${PARALLAX_DOCTEST_INCLUDE_DIR})
target_compile_definitions(parallax_test_main PUBLIC DOCTEST_CONFIG_SUPER_FAST_ASSERTS
    PARALLAX_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
target_compile_options(parallax_test_main PUBLIC ${PARALLAX_WARNINGS} -O2)

file(GLOB_RECURSE PARALLAX_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
list(FILTER PARALLAX_TEST_SOURCES EXCLUDE REGEX "/consumers/")
foreach(src ${PARALLAX_TEST_SOURCES})
    file(RELATIVE_PATH rel ${CMAKE_CURRENT_SOURCE_DIR} ${src})
    string(REGEX REPLACE "\\.cpp$" "" name ${rel})
    string(REPLACE "/" "_" name ${name})
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE parallax_test_main)
    add_test(NAME ${name} COMMAND ${name} WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
endforeach()
