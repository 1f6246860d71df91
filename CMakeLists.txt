cmake_minimum_required(VERSION 3.21)
project(pavecloud VERSION 0.1.0 LANGUAGES CXX DESCRIPTION "Pavement distress in 3D point clouds")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(PAVE_BUILD_TESTS "Build the tests" ${PROJECT_IS_TOP_LEVEL})
option(PAVE_BUILD_BENCH "Build the benchmarks" OFF)
option(PAVE_BUILD_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
option(PAVE_WERROR "Treat warnings as errors" ${PROJECT_IS_TOP_LEVEL})

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nanoflann REQUIRED)
find_package(TBB REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(GDAL 3 REQUIRED) # GeoTIFF, GeoJSON, GeoPackage and PNG of the report set
find_package(fmt 9 REQUIRED) # messages (GCC 12 has no std::format)
find_package(Threads REQUIRED)
# `pavecloud batch` over MPI ranks (Open MPI: libopenmpi-dev); without it a batch runs in one process.
set(MPI_CXX_SKIP_MPICXX ON) # the C API from C++, not the C++ bindings MPI-3 dropped
find_package(MPI COMPONENTS CXX)

if(PAVE_BUILD_FUZZ)
  # Everything instrumented for coverage and checked by ASan and UBSan; fuzz/ adds the driver.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

set(PAVE_WARNINGS -Wall -Wextra -Wpedantic)
if(PAVE_WERROR)
  list(APPEND PAVE_WARNINGS -Werror)
endif()

# The installed library: one folder per module, each listing its sources (docs/architecture.md).
add_library(pavecloud)
foreach(module core geometry io level raster wavelet surface cluster registration segment measure pipeline report)
  add_subdirectory(src/${module})
endforeach()
add_library(pave::pavecloud ALIAS pavecloud)
target_include_directories(pavecloud
  PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>
  PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(pavecloud PUBLIC Eigen3::Eigen PRIVATE nanoflann::nanoflann TBB::tbb nlohmann_json::nlohmann_json GDAL::GDAL fmt::fmt)
target_compile_options(pavecloud PRIVATE ${PAVE_WARNINGS})
set_target_properties(pavecloud PROPERTIES POSITION_INDEPENDENT_CODE ON)
# Eigen, TBB and the standard library parsed once per target, not again in every file (they took up
# to half of a file's compile time, and `make demo` compiles the library on a fresh machine).
set(PAVE_PRECOMPILED <Eigen/Dense> <Eigen/Geometry> <tbb/parallel_for.h> <algorithm> <array> <cmath> <cstddef>
    <cstdint> <functional> <limits> <map> <memory> <numeric> <optional> <span> <string> <string_view> <vector>)
target_precompile_headers(pavecloud PRIVATE ${PAVE_PRECOMPILED})
add_subdirectory(src/synth)
add_subdirectory(src/eval)
add_subdirectory(src/batch)

add_executable(pavecloud-cli
  apps/pavecloud/main.cpp
  apps/pavecloud/commands.cpp
  apps/pavecloud/info.cpp
  apps/pavecloud/stitch.cpp
  apps/pavecloud/follow.cpp
  apps/pavecloud/detect.cpp
  apps/pavecloud/survey.cpp
  apps/pavecloud/batch.cpp
  apps/pavecloud/synth.cpp
  apps/pavecloud/demo.cpp
  apps/pavecloud/eval.cpp
  apps/pavecloud/eval_measurements.cpp
)
set_target_properties(pavecloud-cli PROPERTIES OUTPUT_NAME pavecloud)
target_include_directories(pavecloud-cli PRIVATE ${PROJECT_SOURCE_DIR}/apps/pavecloud)
target_link_libraries(pavecloud-cli PRIVATE pave::pavecloud pave::batch pave::synth pave::eval CLI11::CLI11 nlohmann_json::nlohmann_json fmt::fmt TBB::tbb)
target_compile_definitions(pavecloud-cli PRIVATE PAVE_VERSION="${PROJECT_VERSION}")
target_compile_options(pavecloud-cli PRIVATE ${PAVE_WARNINGS})
# CLI11 2.1 is header-only with inline virtual functions: every file that builds a CLI::App compiles
# all of them again (8 s a file at -O3). Two unity batches compile them twice instead of ten times,
# and no precompiled header is worth its build for two files.
set_target_properties(pavecloud-cli PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 5)

include(GNUInstallDirs)
install(TARGETS pavecloud EXPORT pavecloudTargets)
install(TARGETS pavecloud-cli)
install(DIRECTORY include/pave DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
  PATTERN synth.hpp EXCLUDE PATTERN eval.hpp EXCLUDE)
install(EXPORT pavecloudTargets NAMESPACE pave:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/pavecloud)
include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/pavecloudConfig.cmake.in ${PROJECT_BINARY_DIR}/pavecloudConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/pavecloud)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/pavecloudConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/pavecloudConfig.cmake ${PROJECT_BINARY_DIR}/pavecloudConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/pavecloud)

if(PAVE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(PAVE_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(PAVE_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()
