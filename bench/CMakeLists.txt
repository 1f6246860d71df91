find_package(benchmark REQUIRED)

add_executable(pavecloud-bench
  bench_io.cpp
  bench_synth.cpp
)
target_link_libraries(pavecloud-bench PRIVATE pave::pavecloud benchmark::benchmark_main)
target_compile_options(pavecloud-bench PRIVATE ${PAVE_WARNINGS})

# Stitching compared as in the structured-light paper's Table 2 (issue 4): its own main(), prints a
# table. Open3D (Debian libopen3d-dev) gives the FPFH and ICP baselines; without it they are left out.
add_executable(pavecloud-bench-stitch bench_stitch.cpp)
target_link_libraries(pavecloud-bench-stitch PRIVATE pave::pavecloud)
target_compile_options(pavecloud-bench-stitch PRIVATE ${PAVE_WARNINGS})
# Open3D's version file accepts only an exact version request, so the version is checked here.
find_package(Open3D QUIET)
if(Open3D_FOUND AND Open3D_VERSION VERSION_GREATER_EQUAL 0.16)
  target_link_libraries(pavecloud-bench-stitch PRIVATE Open3D::Open3D)
  target_compile_definitions(pavecloud-bench-stitch PRIVATE PAVE_HAVE_OPEN3D=1)
else()
  message(STATUS "Open3D not found: pavecloud-bench-stitch runs without the Open3D baselines")
endif()

# Rut segmentation compared as in the structured-light paper's Table 3 (issue 5): its own main(),
# prints a table. Open3D times its ClusterDBSCAN on the same candidates; without it that is left out.
add_executable(pavecloud-bench-segment bench_segment.cpp)
target_link_libraries(pavecloud-bench-segment PRIVATE pave::pavecloud)
target_compile_options(pavecloud-bench-segment PRIVATE ${PAVE_WARNINGS})
if(Open3D_FOUND AND Open3D_VERSION VERSION_GREATER_EQUAL 0.16)
  target_link_libraries(pavecloud-bench-segment PRIVATE Open3D::Open3D)
  target_compile_definitions(pavecloud-bench-segment PRIVATE PAVE_HAVE_OPEN3D=1)
endif()

# The UAV method against synthetic road truth (issue 6): its own main(), prints a table and the
# acceptance. Open3D times its ClusterDBSCAN on the same candidates; without it that is left out.
add_executable(pavecloud-bench-uav bench_uav.cpp)
target_link_libraries(pavecloud-bench-uav PRIVATE pave::pavecloud)
target_compile_options(pavecloud-bench-uav PRIVATE ${PAVE_WARNINGS})
if(Open3D_FOUND AND Open3D_VERSION VERSION_GREATER_EQUAL 0.16)
  target_link_libraries(pavecloud-bench-uav PRIVATE Open3D::Open3D)
  target_compile_definitions(pavecloud-bench-uav PRIVATE PAVE_HAVE_OPEN3D=1)
endif()
