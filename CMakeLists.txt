cmake_minimum_required(VERSION 3.18...3.31)
project(cdprkit LANGUAGES CXX)

find_package(Python 3.10 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(nanobind CONFIG REQUIRED)

nanobind_add_module(_core NB_STATIC NOMINSIZE cdprkit/cpp/bindings.cpp cdprkit/cpp/bindings_testing.cpp
                     cdprkit/cpp/src/solver.cpp cdprkit/cpp/src/pose_solver.cpp)
target_compile_features(_core PRIVATE cxx_std_17)
target_include_directories(_core PRIVATE cdprkit/cpp/include)
# NOMINSIZE: nanobind would otherwise add -Os, which turns off the vectorisation the products rely on.
# Interval arithmetic needs IEEE semantics: no fast-math, no contraction of a*b+c into an FMA
# (-fno-math-errno only lets sqrt compile to the correctly rounded instruction).
target_compile_options(_core PRIVATE -fno-fast-math -ffp-contract=off -fno-math-errno)
install(TARGETS _core LIBRARY DESTINATION cdprkit)
