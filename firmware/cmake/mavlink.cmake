# The link's MAVLink 2 C headers, generated at build time by pymavlink's mavgen from its bundled
# common.xml (tools/mavgen.py) into the including build's directory; nothing generated is committed.
# Included by firmware/CMakeLists.txt and sim/CMakeLists.txt. Defines QZ_MAVLINK_DIR and the target
# qz_mavlink. QZ_PYTHON: a Python with pymavlink (make passes the project's .venv).
set(QZ_PYTHON "" CACHE FILEPATH "Python interpreter with pymavlink, for mavgen")
if(NOT QZ_PYTHON)
    find_program(QZ_PYTHON_FOUND NAMES python3 python REQUIRED)
    set(QZ_PYTHON "${QZ_PYTHON_FOUND}")
endif()
execute_process(COMMAND "${QZ_PYTHON}" -c "import pymavlink" RESULT_VARIABLE QZ_HAVE_PYMAVLINK
                OUTPUT_QUIET ERROR_QUIET)
if(NOT QZ_HAVE_PYMAVLINK EQUAL 0)
    message(FATAL_ERROR "${QZ_PYTHON} cannot import pymavlink, which generates the MAVLink headers: "
                        "pass -DQZ_PYTHON=/path/to/.venv/bin/python (make venv creates one)")
endif()
set(QZ_MAVLINK_DIR "${CMAKE_BINARY_DIR}/mavlink")
set(QZ_MAVGEN "${CMAKE_CURRENT_LIST_DIR}/../../tools/mavgen.py")
add_custom_command(
    OUTPUT "${QZ_MAVLINK_DIR}/common/mavlink.h"
    COMMAND "${QZ_PYTHON}" "${QZ_MAVGEN}" "${QZ_MAVLINK_DIR}"
    DEPENDS "${QZ_MAVGEN}"
    COMMENT "Generating the MAVLink 2 C headers (pymavlink mavgen, common.xml)"
    VERBATIM)
add_custom_target(qz_mavlink DEPENDS "${QZ_MAVLINK_DIR}/common/mavlink.h")
