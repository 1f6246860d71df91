target_sources(pavecloud PRIVATE
  rigid.cpp
  icp.cpp
  match.cpp
  pair.cpp
  stitch.cpp
  correlate.cpp
  rim.cpp
  fpfh.cpp
)
