cmake_minimum_required(VERSION 3.18...3.31)
if(NOT DEFINED SKBUILD_PROJECT_VERSION)
  set(SKBUILD_PROJECT_VERSION 0.0.0)  # a plain CMake build, outside pip
endif()
project(cdprkit VERSION ${SKBUILD_PROJECT_VERSION} LANGUAGES CXX)

find_package(Python 3.10 REQUIRED COMPONENTS Interpreter Development.Module NumPy)
find_package(nanobind CONFIG REQUIRED)
find_package(Threads REQUIRED)

# JSON for the bundle reader: nlohmann/json, a private build dependency of the library (nothing of it
# is in the installed headers). A system copy if CMake finds one, else the headers of the
# nlohmann_json Python package (a build requirement in pyproject.toml).
find_package(nlohmann_json 3.10 CONFIG QUIET)
if(NOT nlohmann_json_FOUND)
  execute_process(
    COMMAND "${Python_EXECUTABLE}" -c
            "import importlib.util, pathlib; spec = importlib.util.find_spec('nlohmann_json'); print(pathlib.Path(spec.origin).parent / 'include')"
    OUTPUT_VARIABLE CDPRKIT_NLOHMANN_INCLUDE OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE CDPRKIT_NLOHMANN_RESULT)
  if(NOT CDPRKIT_NLOHMANN_RESULT EQUAL 0 OR NOT EXISTS "${CDPRKIT_NLOHMANN_INCLUDE}/nlohmann/json.hpp")
    message(FATAL_ERROR "nlohmann/json not found: pip install nlohmann_json (a build requirement of cdprkit)")
  endif()
  add_library(nlohmann_json::nlohmann_json INTERFACE IMPORTED)
  target_include_directories(nlohmann_json::nlohmann_json INTERFACE "${CDPRKIT_NLOHMANN_INCLUDE}")
endif()

# Interval arithmetic needs IEEE semantics: no fast-math, no contraction of a*b+c into an FMA
# (-fno-math-errno only lets sqrt compile to the correctly rounded instruction).
set(CDPRKIT_IEEE_FLAGS -fno-fast-math -ffp-contract=off -fno-math-errno)

# The compiled library for C++ controllers (cdprkit/cpp/include/cdprkit/cdprkit.hpp), static and
# position independent; the Python module links the same objects.
add_library(cdprkit STATIC cdprkit/cpp/src/solver.cpp cdprkit/cpp/src/pose_solver.cpp cdprkit/cpp/src/bundle.cpp
                           cdprkit/cpp/src/sha256.cpp)
add_library(cdprkit::cdprkit ALIAS cdprkit)
set_target_properties(cdprkit PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_features(cdprkit PUBLIC cxx_std_17)
target_include_directories(cdprkit PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/cdprkit/cpp/include>
                                          $<INSTALL_INTERFACE:cdprkit/include>)
target_compile_options(cdprkit PRIVATE ${CDPRKIT_IEEE_FLAGS})
target_compile_definitions(cdprkit PRIVATE CDPRKIT_VERSION="${SKBUILD_PROJECT_VERSION}")
target_link_libraries(cdprkit PRIVATE $<BUILD_INTERFACE:nlohmann_json::nlohmann_json> PUBLIC Threads::Threads)

nanobind_add_module(_core NB_STATIC NOMINSIZE cdprkit/cpp/bindings.cpp cdprkit/cpp/bindings_testing.cpp)
target_compile_features(_core PRIVATE cxx_std_17)
target_include_directories(_core PRIVATE cdprkit/cpp/include)
target_link_libraries(_core PRIVATE cdprkit Python::NumPy)  # NumPy: its C API's headers (bindings.cpp)
# NOMINSIZE: nanobind would otherwise add -Os, which turns off the vectorisation the products rely on.
target_compile_options(_core PRIVATE ${CDPRKIT_IEEE_FLAGS})
install(TARGETS _core LIBRARY DESTINATION cdprkit)

# The CMake package in the wheel, below site-packages/cdprkit: include/ (the API header only: the
# solver's headers are compiled into the library with the flags above, so a controller built with
# -ffast-math cannot inline its own copy of them), lib/libcdprkit.a and lib/cmake/cdprkit/.
# cdprkit.cmake_dir() in Python returns that last folder.
include(CMakePackageConfigHelpers)
set(CDPRKIT_CMAKE_DIR cdprkit/lib/cmake/cdprkit)
install(TARGETS cdprkit EXPORT cdprkitTargets ARCHIVE DESTINATION cdprkit/lib)
install(FILES cdprkit/cpp/include/cdprkit/cdprkit.hpp cdprkit/cpp/include/cdprkit/status.hpp
        DESTINATION cdprkit/include/cdprkit)
install(EXPORT cdprkitTargets NAMESPACE cdprkit:: DESTINATION ${CDPRKIT_CMAKE_DIR})
configure_package_config_file(cmake/cdprkitConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/cdprkitConfig.cmake
                              INSTALL_DESTINATION ${CDPRKIT_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/cdprkitConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/cdprkitConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/cdprkitConfigVersion.cmake
        DESTINATION ${CDPRKIT_CMAKE_DIR})
