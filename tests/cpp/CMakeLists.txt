# What tests/test_cpp_library.py builds against the installed package: the example itself (its own
# CMakeLists.txt, unchanged) and a small checker of the library's sha256 and load errors.
cmake_minimum_required(VERSION 3.18...3.31)
project(cdprkit_cpp_tests LANGUAGES CXX)

find_package(cdprkit CONFIG REQUIRED)

add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/../../examples/cpp example)
add_executable(cdprkit_check check.cpp)
target_link_libraries(cdprkit_check PRIVATE cdprkit::cdprkit)
