# Consumer: parallax installed somewhere (`cmake --install build --prefix P`), found with
# find_package; configure with -DCMAKE_PREFIX_PATH=P.
cmake_minimum_required(VERSION 3.20)
project(parallax_consumer_find_package LANGUAGES CXX)
find_package(parallax 0.1 REQUIRED)
add_executable(consumer ../forward.cpp)
target_link_libraries(consumer PRIVATE parallax::parallax)
