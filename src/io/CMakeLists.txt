target_sources(pavecloud PRIVATE
  atomic_write.cpp
  detail.cpp
  io.cpp
  ply.cpp
  las.cpp
  pcd.cpp
  xyz.cpp
)
