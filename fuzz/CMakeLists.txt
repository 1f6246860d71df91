# libFuzzer targets, one per reader: `make fuzz`, then e.g.
#   build-fuzz/fuzz/fuzz_ply -max_total_time=600 -rss_limit_mb=2048 corpus_ply/ fuzz/seeds/ply/
foreach(reader ply las pcd xyz)
  add_executable(fuzz_${reader} fuzz_${reader}.cpp)
  target_link_libraries(fuzz_${reader} PRIVATE pave::pavecloud)
  target_link_options(fuzz_${reader} PRIVATE -fsanitize=fuzzer)
endforeach()
