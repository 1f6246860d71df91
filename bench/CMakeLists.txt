find_package(benchmark REQUIRED)

add_executable(pavecloud-bench
  bench_io.cpp
  bench_synth.cpp
)
target_link_libraries(pavecloud-bench PRIVATE pave::pavecloud benchmark::benchmark_main)
target_compile_options(pavecloud-bench PRIVATE ${PAVE_WARNINGS})
