# pave::synth: synthetic pavements and sensor scans with their exact truth (docs/synth.md). The command,
# the tests and the benchmarks link it; the installed library does not hold it.
add_library(pavecloud-synth STATIC
  texture.cpp
  surface.cpp
  distress.cpp
  camera.cpp
  truth.cpp
  uav.cpp
  sampling.cpp
  patch.cpp
  section.cpp
)
add_library(pave::synth ALIAS pavecloud-synth)
target_include_directories(pavecloud-synth PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(pavecloud-synth PUBLIC pave::pavecloud PRIVATE TBB::tbb nlohmann_json::nlohmann_json GDAL::GDAL fmt::fmt)
target_compile_options(pavecloud-synth PRIVATE ${PAVE_WARNINGS})
# the library's precompiled headers (same flags)
set_target_properties(pavecloud-synth PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_precompile_headers(pavecloud-synth REUSE_FROM pavecloud)
