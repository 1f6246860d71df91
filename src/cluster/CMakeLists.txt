target_sources(pavecloud PRIVATE
  cell_grid.cpp
  dbscan.cpp
  dbscan_params.cpp
  silhouette.cpp
)
