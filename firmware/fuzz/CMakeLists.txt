# The libFuzzer target for the ground link (see fuzz_node.c) and its seed corpus generator.
# Configured from firmware/CMakeLists.txt with -DQZ_FUZZ=ON (clang); make fuzz-smoke / make fuzz.
add_executable(fuzz_node fuzz_node.c)
target_compile_options(fuzz_node PRIVATE ${QZ_WARNINGS} -fsanitize=fuzzer)
target_link_options(fuzz_node PRIVATE -fsanitize=fuzzer)
target_link_libraries(fuzz_node PRIVATE quetzal_core m)

# Writes seed inputs built with the generated MAVLink helpers: make fuzz-build runs it.
add_executable(fuzz_corpus fuzz_corpus.c)
target_compile_options(fuzz_corpus PRIVATE ${QZ_WARNINGS})
target_link_libraries(fuzz_corpus PRIVATE quetzal_core m)

# The framing property (see fuzz_frame.c): the framer against a reference, and a frame after any
# garbage found. It calls the link's private framer, so it sees the core's private headers.
add_executable(fuzz_frame fuzz_frame.c)
target_compile_options(fuzz_frame PRIVATE ${QZ_WARNINGS} -fsanitize=fuzzer)
target_link_options(fuzz_frame PRIVATE -fsanitize=fuzzer)
target_include_directories(fuzz_frame PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/../src")
target_link_libraries(fuzz_frame PRIVATE quetzal_core m)
