# A controller-style program against the installed cdprkit CMake package:
#   cmake -S examples/cpp -B build-example -DCMAKE_PREFIX_PATH="$(python -c 'import cdprkit; print(cdprkit.cmake_dir())')"
#   cmake --build build-example && build-example/cdprkit_example BUNDLE LENGTHS.csv
cmake_minimum_required(VERSION 3.18...3.31)
project(cdprkit_example LANGUAGES CXX)

find_package(cdprkit CONFIG REQUIRED)

add_executable(cdprkit_example main.cpp)
target_link_libraries(cdprkit_example PRIVATE cdprkit::cdprkit)
