find_package(benchmark REQUIRED)

add_executable(pavecloud-bench
  bench_io.cpp
  bench_synth.cpp
)
target_link_libraries(pavecloud-bench PRIVATE pave::pavecloud pave::synth benchmark::benchmark_main)
target_compile_options(pavecloud-bench PRIVATE ${PAVE_WARNINGS})

# Open3D (Debian libopen3d-dev) gives the baselines the benchmarks time beside pavecloud; without it
# they are left out. Its version file accepts only an exact version request, so the version is
# checked here.
find_package(Open3D QUIET)
set(PAVE_BENCH_OPEN3D OFF)
if(Open3D_FOUND AND Open3D_VERSION VERSION_GREATER_EQUAL 0.16)
  set(PAVE_BENCH_OPEN3D ON)
else()
  message(STATUS "Open3D not found: the benchmarks run without the Open3D baselines")
endif()

# A benchmark with its own main() that prints a table and the issue's acceptance.
function(pave_table_bench name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE pave::pavecloud pave::synth pave::eval)
  target_compile_options(${name} PRIVATE ${PAVE_WARNINGS})
  if(PAVE_BENCH_OPEN3D)
    target_link_libraries(${name} PRIVATE Open3D::Open3D)
    target_compile_definitions(${name} PRIVATE PAVE_HAVE_OPEN3D=1)
  endif()
endfunction()

# Stitching as in the structured-light paper's Table 2 (issue 4), beside Open3D's FPFH and ICP.
pave_table_bench(pavecloud-bench-stitch bench_stitch.cpp)
# Rut segmentation as in the paper's Table 3 (issue 5), beside Open3D's ClusterDBSCAN.
pave_table_bench(pavecloud-bench-segment bench_segment.cpp)
# The UAV method against synthetic road truth (issue 6), beside Open3D's ClusterDBSCAN.
pave_table_bench(pavecloud-bench-uav bench_uav.cpp)
# Default detection on real scans with truth and on each sensor's synthetic patches (issue 14).
pave_table_bench(pavecloud-bench-real bench_real.cpp)
target_compile_definitions(pavecloud-bench-real PRIVATE PAVE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# pavecloud batch in one process and on two MPI ranks, and its scheduling overhead (issue 17).
pave_table_bench(pavecloud-bench-batch bench_batch.cpp)
target_link_libraries(pavecloud-bench-batch PRIVATE pave::batch nlohmann_json::nlohmann_json fmt::fmt)
target_compile_definitions(pavecloud-bench-batch PRIVATE PAVE_CLI="$<TARGET_FILE:pavecloud-cli>"
                           PAVE_MPIEXEC="${MPIEXEC_EXECUTABLE}")
