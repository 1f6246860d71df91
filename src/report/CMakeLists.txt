target_sources(pavecloud PRIVATE
  poses.cpp
  report.cpp
  summary.cpp
  csv.cpp
  grids.cpp
  gdal.cpp
  image.cpp
  font.cpp
  colour.cpp
  map_view.cpp
  maps.cpp
  plot.cpp
  html.cpp
  set.cpp
)
