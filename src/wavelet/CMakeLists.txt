target_sources(pavecloud PRIVATE
  filters.cpp
  kernel.cpp
  multilevel.cpp
  texture.cpp
)
