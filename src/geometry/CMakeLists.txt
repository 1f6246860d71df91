target_sources(pavecloud PRIVATE
  polygon.cpp
  alpha_shape.cpp
  plane.cpp
  rotation.cpp
)
