target_sources(pavecloud PRIVATE
  normals.cpp
  voxel.cpp
  road.cpp
  distress_points.cpp
)
