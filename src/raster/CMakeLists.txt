target_sources(pavecloud PRIVATE
  raster.cpp
)
