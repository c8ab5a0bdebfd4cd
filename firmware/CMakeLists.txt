# The Quetzal C core and its C tests, for the host (tests under ASan/UBSan)
# or, with cmake/arm-none-eabi.cmake, for a Cortex-M4F (tests under QEMU).
#
#   cmake -S firmware -B build/host -G Ninja -DQZ_SANITIZE=ON
#   cmake -S firmware -B build/arm  -G Ninja -DCMAKE_TOOLCHAIN_FILE=firmware/cmake/arm-none-eabi.cmake
#   ctest --test-dir build/<host|arm> --output-on-failure
cmake_minimum_required(VERSION 3.25)
project(quetzal_firmware LANGUAGES C)

# Strict ISO C11 rather than gnu11: besides rejecting extensions, it makes gcc
# default to -ffp-contract=off, so no multiply-add is fused on one target and
# not the other, and host and Cortex-M4 results agree closely.
set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)

option(QZ_SANITIZE "Host only: build everything with AddressSanitizer and UBSan" OFF)

# -Wdouble-promotion keeps stray double arithmetic out of the core: on the
# single-precision FPU it would become slow soft-float library calls.
set(QZ_WARNINGS
    -Wall -Wextra -Wpedantic -Wshadow -Wdouble-promotion -Wconversion -Werror)

if(QZ_SANITIZE)
    if(CMAKE_CROSSCOMPILING)
        message(FATAL_ERROR "QZ_SANITIZE is for host builds; there are no sanitizer runtimes for arm-none-eabi")
    endif()
    # Abort at the first report, so a sanitizer finding fails the test.
    add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
    add_link_options(-fsanitize=address,undefined)
endif()

# libFuzzer (clang only): cmake -S firmware -B build/fuzz -DCMAKE_C_COMPILER=clang -DQZ_FUZZ=ON.
# The core gets the fuzzer's coverage hooks and both sanitizers; fuzz/ links the fuzzer's main.
option(QZ_FUZZ "Host, clang: build the libFuzzer target fuzz_node and its seed corpus generator" OFF)
if(QZ_FUZZ)
    if(CMAKE_CROSSCOMPILING OR NOT CMAKE_C_COMPILER_ID MATCHES "Clang")
        message(FATAL_ERROR "QZ_FUZZ needs a host clang (-DCMAKE_C_COMPILER=clang)")
    endif()
    add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
                        -fno-omit-frame-pointer)
    add_link_options(-fsanitize=address,undefined)
endif()

# ---------------------------------------------------------------- MAVLink
include("${CMAKE_CURRENT_SOURCE_DIR}/cmake/mavlink.cmake")

# ---------------------------------------------------------------- the core
# CONFIGURE_DEPENDS: a new module or test file is picked up by the next build
# without re-running cmake by hand.
file(GLOB QZ_CORE_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.c")
if(NOT QZ_CORE_SOURCES)
    message(FATAL_ERROR "no core sources in ${CMAKE_CURRENT_SOURCE_DIR}/src")
endif()

add_library(quetzal_core STATIC ${QZ_CORE_SOURCES})
target_include_directories(quetzal_core PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_compile_options(quetzal_core PRIVATE ${QZ_WARNINGS})
target_link_libraries(quetzal_core PUBLIC m)
# SYSTEM: the generated code is not held to the core's warning flags; the core's own code is.
# PUBLIC, so the C tests can build and decode frames with the same helpers.
target_include_directories(quetzal_core SYSTEM PUBLIC "${QZ_MAVLINK_DIR}")
add_dependencies(quetzal_core qz_mavlink)

# ---------------------------------------------------------------- the port
if(CMAKE_CROSSCOMPILING)
    set(QZ_PORT_DIR "${CMAKE_CURRENT_SOURCE_DIR}/port/qemu-m4")
    set(QZ_LINKER_SCRIPT "${QZ_PORT_DIR}/mps2_an386.ld")

    # An object library, not a static one: nothing references the vector
    # table, so an archive member holding it would never be pulled in.
    add_library(qz_qemu_m4 OBJECT "${QZ_PORT_DIR}/startup.c")
    target_compile_options(qz_qemu_m4 PRIVATE ${QZ_WARNINGS})
    # The port brings its own reset handler instead of rdimon's crt0, and
    # links newlib with librdimon for semihosted stdio and exit status.
    target_link_options(qz_qemu_m4 INTERFACE
        -nostartfiles --specs=rdimon.specs "-T${QZ_LINKER_SCRIPT}")

    # Instruction counts of the hot functions (make bench runs it under QEMU with -icount).
    add_executable(bench_m4 "${QZ_PORT_DIR}/bench_m4.c" "${QZ_PORT_DIR}/bench_m4_flight.c")
    target_compile_options(bench_m4 PRIVATE ${QZ_WARNINGS} -Wno-double-promotion)
    target_link_libraries(bench_m4 PRIVATE quetzal_core m qz_qemu_m4)
    set_property(TARGET bench_m4 APPEND PROPERTY LINK_DEPENDS "${QZ_LINKER_SCRIPT}")

    # The whole flight firmware on the emulated board, MAVLink on UART0 (run-flight.sh runs it).
    file(GLOB QZ_FLIGHT_SOURCES CONFIGURE_DEPENDS "${QZ_PORT_DIR}/flight/*.c")
    add_executable(qz_flight_qemu ${QZ_FLIGHT_SOURCES})
    set_target_properties(qz_flight_qemu PROPERTIES SUFFIX ".elf")
    target_compile_options(qz_flight_qemu PRIVATE ${QZ_WARNINGS})
    target_link_libraries(qz_flight_qemu PRIVATE quetzal_core m qz_qemu_m4)
    set_property(TARGET qz_flight_qemu APPEND PROPERTY LINK_DEPENDS "${QZ_LINKER_SCRIPT}")

    # Fail at configure time, not with 8 puzzling test failures.
    find_program(QZ_QEMU qemu-system-arm REQUIRED)
    set(CMAKE_CROSSCOMPILING_EMULATOR "${QZ_PORT_DIR}/run-qemu.sh")
endif()

# ---------------------------------------------------------------- the fuzz target
if(QZ_FUZZ)
    add_subdirectory(fuzz)
endif()

# ---------------------------------------------------------------- the tests
enable_testing()

file(GLOB QZ_TEST_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/tests/test_*.c")
foreach(test_source IN LISTS QZ_TEST_SOURCES)
    get_filename_component(test_name "${test_source}" NAME_WE)
    add_executable(${test_name} "${test_source}")
    # Tests print doubles through printf, which is fine outside the core.
    target_compile_options(${test_name} PRIVATE ${QZ_WARNINGS} -Wno-double-promotion)
    target_link_libraries(${test_name} PRIVATE quetzal_core m)
    if(CMAKE_CROSSCOMPILING)
        target_link_libraries(${test_name} PRIVATE qz_qemu_m4)
        set_property(TARGET ${test_name} APPEND PROPERTY LINK_DEPENDS "${QZ_LINKER_SCRIPT}")
    endif()
    # On ARM, ctest prefixes the command with CMAKE_CROSSCOMPILING_EMULATOR.
    add_test(NAME ${test_name} COMMAND ${test_name})
    # run-qemu.sh stops a hung image after 60 s itself; this is the backstop.
    set_tests_properties(${test_name} PROPERTIES TIMEOUT 90)
    if(QZ_SANITIZE)
        set_tests_properties(${test_name} PROPERTIES ENVIRONMENT "UBSAN_OPTIONS=print_stacktrace=1")
    endif()
endforeach()
# The parameter doc is checked against the C table (on QEMU too: semihosting opens host files).
if(TARGET test_params_doc)
    target_compile_definitions(test_params_doc PRIVATE
        QZ_PARAMS_DOC="${CMAKE_CURRENT_SOURCE_DIR}/../docs/parameters.md")
endif()
