/*
 * Private to the simulator's sources: the random generator's core and the ziggurat's common path,
 * inline so that they compile into the IMU's sensor loop (qs_imu.c), where nearly every normal
 * deviate is drawn; the seeding, the rare paths and the table are in qs_rng.c. The public draws
 * are qs_rng_uniform and qs_rng_normal (qzsim/qs_imu.h).
 */
#ifndef QS_RNG_PRIV_H
#define QS_RNG_PRIV_H

#include <math.h>
#include <stdbool.h>
#include <stdint.h>

enum { QS_ZIG_LAYERS = 128 };

/* The strips' right edges x[0..128] (qs_rng.c says how they were found). */
extern const double qs_zig_x[QS_ZIG_LAYERS + 1];

/* Fills a xoshiro256** state from the seed (never the all-zero state, whatever the seed). */
void qs_rng_seed(uint64_t state[4], uint64_t seed);

static inline uint64_t qs_rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

/* xoshiro256** (Blackman & Vigna, "Scrambled linear pseudorandom number generators", 2021).
 * The ** scrambler leaves no weak low bits, so the ziggurat may take its layer index from them. */
static inline uint64_t qs_rng_next(uint64_t s[4])
{
    const uint64_t out = qs_rotl(s[1] * 5u, 7) * 9u;
    const uint64_t t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = qs_rotl(s[3], 45);
    return out;
}

/* One attempt: true when the point lands in the part of its strip wholly under the curve,
 * as about 97 % of draws do. */
static inline bool qs_zig_try(uint64_t s[4], int *i, double *u, double *x)
{
    const uint64_t r = qs_rng_next(s);
    *i = (int)(r & (QS_ZIG_LAYERS - 1));
    /* The top 53 bits, independent of the index bits, give u in [-1, 1). */
    *u = (double)(int64_t)(r >> 11) * 0x1.0p-52 - 1.0;
    *x = *u * qs_zig_x[*i];
    return fabs(*x) < qs_zig_x[*i + 1];
}

/* The rare rest (the wedges and the tail), out of line so that the common path stays small. */
double qs_zig_edge(uint64_t s[4], int i, double u, double x);

/* A standard normal deviate. */
static inline double qs_zig_normal(uint64_t s[4])
{
    int i;
    double u, x;
    return qs_zig_try(s, &i, &u, &x) ? x : qs_zig_edge(s, i, u, x);
}

#endif
