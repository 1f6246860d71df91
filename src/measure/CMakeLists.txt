target_sources(pavecloud PRIVATE
  profile.cpp
  severity.cpp
  distress.cpp
  distress_rules.cpp
)
