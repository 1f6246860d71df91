target_sources(pavecloud PRIVATE
  detect.cpp
  ruts.cpp
  clusters.cpp
  uav.cpp
)
