/* Vectors, quaternions and rotation matrices (see qz_math.h). */
#include "quetzal/qz_math.h"

#include <math.h>

QzVec3 qz_vec3(float x, float y, float z)
{
    QzVec3 v = {x, y, z};
    return v;
}

QzVec3 qz_vec3_add(QzVec3 a, QzVec3 b) { return qz_vec3(a.x + b.x, a.y + b.y, a.z + b.z); }
QzVec3 qz_vec3_sub(QzVec3 a, QzVec3 b) { return qz_vec3(a.x - b.x, a.y - b.y, a.z - b.z); }
QzVec3 qz_vec3_scale(QzVec3 a, float s) { return qz_vec3(a.x * s, a.y * s, a.z * s); }
float qz_vec3_dot(QzVec3 a, QzVec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }

QzVec3 qz_vec3_cross(QzVec3 a, QzVec3 b)
{
    return qz_vec3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}

float qz_vec3_norm(QzVec3 a) { return sqrtf(qz_vec3_dot(a, a)); }

QzVec3 qz_vec3_normalized(QzVec3 a)
{
    float n = qz_vec3_norm(a);
    if (!(n > 0.0f) || !isfinite(n)) {
        return qz_vec3(0.0f, 0.0f, 0.0f);
    }
    return qz_vec3_scale(a, 1.0f / n);
}

bool qz_vec3_is_finite(QzVec3 a) { return isfinite(a.x) && isfinite(a.y) && isfinite(a.z); }

QzMat3 qz_mat3_identity(void)
{
    QzMat3 r = {{{1.0f, 0.0f, 0.0f}, {0.0f, 1.0f, 0.0f}, {0.0f, 0.0f, 1.0f}}};
    return r;
}

QzMat3 qz_mat3_mul(QzMat3 a, QzMat3 b)
{
    QzMat3 r;
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            r.m[i][j] = a.m[i][0] * b.m[0][j] + a.m[i][1] * b.m[1][j] + a.m[i][2] * b.m[2][j];
        }
    }
    return r;
}

QzVec3 qz_mat3_mul_vec3(QzMat3 a, QzVec3 v)
{
    return qz_vec3(a.m[0][0] * v.x + a.m[0][1] * v.y + a.m[0][2] * v.z,
                   a.m[1][0] * v.x + a.m[1][1] * v.y + a.m[1][2] * v.z,
                   a.m[2][0] * v.x + a.m[2][1] * v.y + a.m[2][2] * v.z);
}

QzMat3 qz_mat3_transpose(QzMat3 a)
{
    QzMat3 r;
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            r.m[i][j] = a.m[j][i];
        }
    }
    return r;
}

QzQuat qz_quat_identity(void)
{
    QzQuat q = {1.0f, 0.0f, 0.0f, 0.0f};
    return q;
}

QzQuat qz_quat_mul(QzQuat a, QzQuat b)
{
    QzQuat r = {
        a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
        a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
        a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
        a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w,
    };
    return r;
}

QzQuat qz_quat_conj(QzQuat q)
{
    QzQuat r = {q.w, -q.x, -q.y, -q.z};
    return r;
}

float qz_quat_norm(QzQuat q) { return sqrtf(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z); }

QzQuat qz_quat_normalized(QzQuat q)
{
    float n = qz_quat_norm(q);
    if (!(n > 0.0f) || !isfinite(n)) {
        return qz_quat_identity();
    }
    float k = 1.0f / n;
    QzQuat r = {q.w * k, q.x * k, q.y * k, q.z * k};
    return r;
}

QzVec3 qz_quat_rotate(QzQuat q, QzVec3 v)
{
    /* v' = v + 2w (u x v) + 2 u x (u x v), u = vector part: cheaper than two products. */
    QzVec3 u = qz_vec3(q.x, q.y, q.z);
    QzVec3 t = qz_vec3_scale(qz_vec3_cross(u, v), 2.0f);
    return qz_vec3_add(qz_vec3_add(v, qz_vec3_scale(t, q.w)), qz_vec3_cross(u, t));
}

QzMat3 qz_quat_to_mat3(QzQuat q)
{
    float ww = q.w * q.w, xx = q.x * q.x, yy = q.y * q.y, zz = q.z * q.z;
    float xy = q.x * q.y, xz = q.x * q.z, yz = q.y * q.z;
    float wx = q.w * q.x, wy = q.w * q.y, wz = q.w * q.z;
    QzMat3 r = {{
        {ww + xx - yy - zz, 2.0f * (xy - wz), 2.0f * (xz + wy)},
        {2.0f * (xy + wz), ww - xx + yy - zz, 2.0f * (yz - wx)},
        {2.0f * (xz - wy), 2.0f * (yz + wx), ww - xx - yy + zz},
    }};
    return r;
}

QzQuat qz_quat_from_mat3(QzMat3 r)
{
    /* Shepperd's method: pivot on the largest of w, x, y, z to avoid dividing by a small number. */
    float tr = r.m[0][0] + r.m[1][1] + r.m[2][2];
    QzQuat q;
    if (tr >= r.m[0][0] && tr >= r.m[1][1] && tr >= r.m[2][2]) {
        float s = 2.0f * sqrtf(fmaxf(1.0f + tr, 0.0f));
        q.w = 0.25f * s;
        q.x = (r.m[2][1] - r.m[1][2]) / s;
        q.y = (r.m[0][2] - r.m[2][0]) / s;
        q.z = (r.m[1][0] - r.m[0][1]) / s;
    } else if (r.m[0][0] >= r.m[1][1] && r.m[0][0] >= r.m[2][2]) {
        float s = 2.0f * sqrtf(fmaxf(1.0f + r.m[0][0] - r.m[1][1] - r.m[2][2], 0.0f));
        q.w = (r.m[2][1] - r.m[1][2]) / s;
        q.x = 0.25f * s;
        q.y = (r.m[0][1] + r.m[1][0]) / s;
        q.z = (r.m[0][2] + r.m[2][0]) / s;
    } else if (r.m[1][1] >= r.m[2][2]) {
        float s = 2.0f * sqrtf(fmaxf(1.0f - r.m[0][0] + r.m[1][1] - r.m[2][2], 0.0f));
        q.w = (r.m[0][2] - r.m[2][0]) / s;
        q.x = (r.m[0][1] + r.m[1][0]) / s;
        q.y = 0.25f * s;
        q.z = (r.m[1][2] + r.m[2][1]) / s;
    } else {
        float s = 2.0f * sqrtf(fmaxf(1.0f - r.m[0][0] - r.m[1][1] + r.m[2][2], 0.0f));
        q.w = (r.m[1][0] - r.m[0][1]) / s;
        q.x = (r.m[0][2] + r.m[2][0]) / s;
        q.y = (r.m[1][2] + r.m[2][1]) / s;
        q.z = 0.25f * s;
    }
    if (q.w < 0.0f) {
        q.w = -q.w;
        q.x = -q.x;
        q.y = -q.y;
        q.z = -q.z;
    }
    return qz_quat_normalized(q);
}

QzQuat qz_quat_from_rotvec(QzVec3 rotvec)
{
    float angle = qz_vec3_norm(rotvec);
    float half = 0.5f * angle;
    /* sin(half)/angle tends to 1/2 - angle^2/48; the series avoids 0/0 below float resolution. */
    float k = angle > 1e-4f ? sinf(half) / angle : 0.5f - angle * angle * (1.0f / 48.0f);
    QzQuat q = {cosf(half), rotvec.x * k, rotvec.y * k, rotvec.z * k};
    return q;
}

QzQuat qz_quat_integrate(QzQuat q, QzVec3 omega_body, float dt)
{
    return qz_quat_normalized(qz_quat_mul(q, qz_quat_from_rotvec(qz_vec3_scale(omega_body, dt))));
}

float qz_us_to_s(uint64_t us)
{
    return (us <= UINT32_MAX ? (float)(uint32_t)us : (float)us) * 1e-6f;
}
