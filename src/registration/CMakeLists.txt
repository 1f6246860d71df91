target_sources(pavecloud PRIVATE
  rigid.cpp
  icp.cpp
  match.cpp
  stitch.cpp
  correlate.cpp
  rim.cpp
  fpfh.cpp
)
