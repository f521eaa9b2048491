# Consumer: parallax's source tree added as a subdirectory (a git submodule, a vendored copy).
# Not top level there, so parallax builds no tests, examples or benches of its own.
cmake_minimum_required(VERSION 3.20)
project(parallax_consumer_add_subdirectory LANGUAGES CXX)
set(PARALLAX_SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/../../.. CACHE PATH "parallax source tree")
add_subdirectory(${PARALLAX_SOURCE_DIR} parallax)
add_executable(consumer ../forward.cpp)
target_link_libraries(consumer PRIVATE parallax::parallax)
