/*
 * The constants and unit conversions every module spells the same way, once (SI inside; degrees
 * and g only at the edges, docs/conventions.md). Each is the float nearest its exact value.
 */
#ifndef QZ_UNITS_H
#define QZ_UNITS_H

#define QZ_PI 3.14159265358979f
#define QZ_RAD_PER_DEG 0.0174532925199f  /* pi / 180 */
#define QZ_DEG_PER_RAD 57.2957795f       /* 180 / pi */
#define QZ_G_MPS2 9.80665f               /* standard gravity, m/s^2 */

#endif
