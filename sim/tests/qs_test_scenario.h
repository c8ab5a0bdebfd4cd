/* A scenario for the sim's runner tests (test_run_pieces.c, test_hil.c): the default vehicle on
 * the gimbal stand with a 1 ms plant step, the default IMU and firmware, seed 7; each test sets
 * its own rates, duration, arming checks and script. */
#ifndef QS_TEST_SCENARIO_H
#define QS_TEST_SCENARIO_H

#include <string.h>

#include "qz_test.h"
#include "qzsim/qs_run.h"

static inline QsScenario qs_test_gimbal_scenario(void)
{
    QsScenario sc;
    memset(&sc, 0, sizeof sc);
    QsVehicleParams v;
    QsMountParams m;
    qs_vehicle_default_params(&v);
    qs_mount_default_params(&m, QS_MOUNT_GIMBAL);
    char err[160];
    QZ_CHECK(qs_plant_init(&sc.plant, &v, &m, 1e-3, err, sizeof err) == 0);
    qs_imu_default_params(&sc.imu);
    sc.seed = 7u;
    sc.firmware = qz_vehicle_default_settings();
    return sc;
}

#endif
