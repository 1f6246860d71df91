target_sources(pavecloud PRIVATE
  core.cpp
  crs.cpp
  stats.cpp
  memory.cpp
  outline.cpp
)
