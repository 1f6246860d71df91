# pave::eval: scores of stitches, segmentations and measurements against ground truth. The command,
# the tests and the benchmarks link it; the installed library does not hold it.
add_library(pavecloud-eval STATIC
  registration.cpp
  segmentation.cpp
  measurements.cpp
)
add_library(pave::eval ALIAS pavecloud-eval)
target_include_directories(pavecloud-eval PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(pavecloud-eval PUBLIC pave::pavecloud PRIVATE nanoflann::nanoflann TBB::tbb fmt::fmt)
target_compile_options(pavecloud-eval PRIVATE ${PAVE_WARNINGS})
# the library's precompiled headers (same flags)
set_target_properties(pavecloud-eval PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_precompile_headers(pavecloud-eval REUSE_FROM pavecloud)
