target_sources(pavecloud PRIVATE
  level.cpp
  dominant.cpp
)
