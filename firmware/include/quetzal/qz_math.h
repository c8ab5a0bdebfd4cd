/*
 * Vectors, quaternions and rotation matrices in single precision.
 *
 * Conventions (docs/conventions.md): quaternions are Hamilton [w, x, y, z];
 * a quaternion q "body-to-world" rotates body components into world
 * components: v_world = q * v_body * conj(q). Matrices are row-major,
 * m[row][col]. All functions are pure and take small values by value.
 */
#ifndef QZ_MATH_H
#define QZ_MATH_H

#include <stdbool.h>
#include <stdint.h>

typedef struct {
    float x, y, z;
} QzVec3;

typedef struct {
    float w, x, y, z;
} QzQuat;

typedef struct {
    float m[3][3]; /* row-major */
} QzMat3;

QzVec3 qz_vec3(float x, float y, float z);
QzVec3 qz_vec3_add(QzVec3 a, QzVec3 b);
QzVec3 qz_vec3_sub(QzVec3 a, QzVec3 b);

/* A time difference in microseconds as seconds. Differences under 2^32 us (71 minutes) convert
 * through 32 bits: the same float, without the 64-bit conversion a Cortex-M4 calls a library for. */
float qz_us_to_s(uint64_t us);
QzVec3 qz_vec3_scale(QzVec3 a, float s);
float qz_vec3_dot(QzVec3 a, QzVec3 b);
QzVec3 qz_vec3_cross(QzVec3 a, QzVec3 b);
float qz_vec3_norm(QzVec3 a);
/* Unit vector along a; returns the zero vector when |a| is zero. */
QzVec3 qz_vec3_normalized(QzVec3 a);
/* True when all components are finite (no NaN or inf). */
bool qz_vec3_is_finite(QzVec3 a);

QzMat3 qz_mat3_identity(void);
QzMat3 qz_mat3_mul(QzMat3 a, QzMat3 b);
QzVec3 qz_mat3_mul_vec3(QzMat3 a, QzVec3 v);
QzMat3 qz_mat3_transpose(QzMat3 a);

QzQuat qz_quat_identity(void);
/* Hamilton product a * b (apply b first, then a). */
QzQuat qz_quat_mul(QzQuat a, QzQuat b);
QzQuat qz_quat_conj(QzQuat q);
float qz_quat_norm(QzQuat q);
/* Unit quaternion along q; returns identity when |q| is zero or not finite. */
QzQuat qz_quat_normalized(QzQuat q);
/* v_world = q * v_body * conj(q), for unit q. */
QzVec3 qz_quat_rotate(QzQuat q, QzVec3 v_body);
/* Matrix R with v_world = R v_body, for unit q. */
QzMat3 qz_quat_to_mat3(QzQuat q);
/* Unit quaternion of a proper rotation matrix R (v_world = R v_body), sign chosen with w >= 0. */
QzQuat qz_quat_from_mat3(QzMat3 r);
/* Rotation by |rotvec| rad about rotvec's direction (exact, also for small angles). */
QzQuat qz_quat_from_rotvec(QzVec3 rotvec);
/*
 * Exact attitude update for a body rate held constant over dt:
 * q(t+dt) = q(t) * exp(omega_body * dt / 2), renormalised.
 * omega_body rad/s in body axes, dt in s.
 */
QzQuat qz_quat_integrate(QzQuat q, QzVec3 omega_body, float dt);

#endif
