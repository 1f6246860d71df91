# pave::batch: many units over MPI ranks, the journal, the merged products (issue 17). Its own
# library above the report module; MPI (Open MPI, libopenmpi-dev) linked when found, else a batch
# runs in one process.
add_library(pavecloud-batch STATIC
  survey.cpp
  manifest.cpp
  journal.cpp
  sha256.cpp
  unit.cpp
  results.cpp
  merge.cpp
  db.cpp
  run.cpp
)
add_library(pave::batch ALIAS pavecloud-batch)
target_include_directories(pavecloud-batch PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(pavecloud-batch PUBLIC pave::pavecloud PRIVATE nlohmann_json::nlohmann_json fmt::fmt Threads::Threads GDAL::GDAL)
if(MPI_CXX_FOUND)
  target_link_libraries(pavecloud-batch PRIVATE MPI::MPI_CXX)
  target_compile_definitions(pavecloud-batch PRIVATE PAVE_HAVE_MPI)
endif()
target_compile_options(pavecloud-batch PRIVATE ${PAVE_WARNINGS})
set_target_properties(pavecloud-batch PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_precompile_headers(pavecloud-batch REUSE_FROM pavecloud)
