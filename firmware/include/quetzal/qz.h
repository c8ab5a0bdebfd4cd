/* Quetzal firmware core: everything public, in dependency order. */
#ifndef QZ_H
#define QZ_H

#include "qz_status.h"
#include "qz_math.h"
#include "qz_units.h"
#include "qz_euler.h"
#include "qz_paper_attitude.h"
#include "qz_ahrs.h"
#include "qz_gyro.h"
#include "qz_mixer.h"
#include "qz_control.h"
#include "qz_esc.h"
#include "qz_airframe.h"
#include "qz_supervisor.h"
#include "qz_vehicle_settings.h"
#include "qz_stages.h"
#include "qz_imu.h"
#include "qz_estimate.h"
#include "qz_setpoint.h"
#include "qz_safety.h"
#include "qz_flight.h"
#include "qz_motors.h"
#include "qz_vehicle.h"
#include "qz_params.h"
#include "qz_link.h"
#include "qz_node.h"
#include "qz_batch.h"

#endif
