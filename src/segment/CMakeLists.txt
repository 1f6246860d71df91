target_sources(pavecloud PRIVATE
  reference.cpp
  intact.cpp
  depth_raster.cpp
  plane_deviation.cpp
  region_growing.cpp
)
