target_sources(pavecloud PRIVATE
  detail.cpp
  io.cpp
  ply.cpp
  las.cpp
  pcd.cpp
  xyz.cpp
)
