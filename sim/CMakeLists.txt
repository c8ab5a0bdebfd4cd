# The simulator (host only): library qzsim from sim/src plus the firmware core
# it runs in the loop, and one test per sim/tests/test_*.c.
#
#   cmake -S sim -B build/sim-host -G Ninja -DQZ_SANITIZE=ON
#   ctest --test-dir build/sim-host --output-on-failure
cmake_minimum_required(VERSION 3.25)
project(quetzal_sim LANGUAGES C)

# ISO C11 as the firmware: no extensions, and gcc does not fuse multiply-adds,
# so the core behaves here as it does in its own build.
set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)

option(QZ_SANITIZE "Build everything with AddressSanitizer and UBSan" OFF)

get_filename_component(QZ_ROOT "${CMAKE_CURRENT_SOURCE_DIR}/.." ABSOLUTE)
set(QZ_FIRMWARE_DIR "${QZ_ROOT}/firmware")

# The sim is double precision on purpose, so no -Wdouble-promotion here; the
# core keeps it (its sources are float-only and must stay so).
set(QS_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Werror)

if(QZ_SANITIZE)
    add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
    add_link_options(-fsanitize=address,undefined)
endif()

# ---------------------------------------------------------------- the firmware core
file(GLOB QZ_CORE_SOURCES CONFIGURE_DEPENDS "${QZ_FIRMWARE_DIR}/src/*.c")
if(NOT QZ_CORE_SOURCES)
    message(FATAL_ERROR "no core sources in ${QZ_FIRMWARE_DIR}/src")
endif()
# The link's MAVLink 2 headers, generated as the firmware's build does.
include("${QZ_FIRMWARE_DIR}/cmake/mavlink.cmake")

add_library(quetzal_core STATIC ${QZ_CORE_SOURCES})
target_include_directories(quetzal_core PUBLIC "${QZ_FIRMWARE_DIR}/include")
target_include_directories(quetzal_core SYSTEM PRIVATE "${QZ_MAVLINK_DIR}")
add_dependencies(quetzal_core qz_mavlink)
target_compile_options(quetzal_core PRIVATE ${QS_WARNINGS} -Wdouble-promotion)
target_link_libraries(quetzal_core PUBLIC m)

# ---------------------------------------------------------------- the simulator
file(GLOB QS_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.c")
if(NOT QS_SOURCES)
    message(FATAL_ERROR "no simulator sources in ${CMAKE_CURRENT_SOURCE_DIR}/src")
endif()
add_library(qzsim STATIC ${QS_SOURCES})
target_include_directories(qzsim
    PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include"
    PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src")
target_compile_options(qzsim PRIVATE ${QS_WARNINGS})
target_link_libraries(qzsim PUBLIC quetzal_core m)

# ---------------------------------------------------------------- the tests
enable_testing()

file(GLOB QS_TEST_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/tests/test_*.c")
foreach(test_source IN LISTS QS_TEST_SOURCES)
    get_filename_component(test_name "${test_source}" NAME_WE)
    add_executable(${test_name} "${test_source}")
    target_include_directories(${test_name} PRIVATE "${QZ_FIRMWARE_DIR}/tests")
    target_compile_options(${test_name} PRIVATE ${QS_WARNINGS})
    target_link_libraries(${test_name} PRIVATE qzsim m)
    add_test(NAME ${test_name} COMMAND ${test_name})
    set_tests_properties(${test_name} PROPERTIES TIMEOUT 120)
    if(QZ_SANITIZE)
        set_tests_properties(${test_name} PROPERTIES ENVIRONMENT "UBSAN_OPTIONS=print_stacktrace=1")
    endif()
endforeach()
