/* The simulator's random numbers: xoshiro256** seeded by splitmix64, uniform deviates, and the
 * ziggurat's table and rare paths for normal ones (the common path is in qs_rng_priv.h). */
#include "qzsim/qs_imu.h"
#include "qs_rng_priv.h"

/* splitmix64 is a bijection of its counter, so four consecutive outputs are never all zero
 * (the one state xoshiro must not start from), whatever the seed. */
static uint64_t splitmix64(uint64_t *x)
{
    uint64_t z = (*x += 0x9e3779b97f4a7c15u);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9u;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebu;
    return z ^ (z >> 31);
}

void qs_rng_seed(uint64_t state[4], uint64_t seed)
{
    uint64_t x = seed;
    for (int k = 0; k < 4; k++) {
        state[k] = splitmix64(&x);
    }
}

/* The shifted value fits in 53 bits: converting it as signed is exact and, on x86-64, one
 * instruction instead of the unsigned conversion's branchy sequence. */
double qs_rng_uniform(uint64_t state[4])
{
    return (double)(int64_t)(qs_rng_next(state) >> 11) * 0x1.0p-53;
}

/* The ziggurat (Marsaglia & Tsang 2000, in the form of Doornik 2005) costs one 64-bit draw, a
 * multiply and a compare for about 97 % of deviates (3 ns here); polar Box-Muller would cost a
 * log, a sqrt and a division per deviate, as the state has no room to keep its second one.
 * Under f(x) = exp(-x^2/2) sit 128 strips of equal area V: strip i (1..127) spans heights
 * f(x[i])..f(x[i+1]) and width x[i], so x[i+1] = sqrt(-2 ln(f(x[i]) + V/x[i])) from x[1] = R;
 * strip 0 is the rectangle under f(R) up to R plus the tail beyond, folded into width
 * x[0] = V/f(R); x[128] = 0. R is the root that closes the recursion at 0 (to 6e-15 in double,
 * solved with scipy); V = R f(R) + sqrt(pi/2) erfc(R/sqrt 2) = 0.009912563035336457. */
static const double kZigR = 3.442619855896652; /* = qs_zig_x[1] */
const double qs_zig_x[QS_ZIG_LAYERS + 1] = {
    3.713086246740364, 3.442619855896652, 3.223084984578619, 3.083228858214214, 2.978696252645017,
    2.894344007018671, 2.823125350545967, 2.761169372384154, 2.706113573118722, 2.656406411258193,
    2.610972248428614, 2.56903362592164, 2.530009672385467, 2.493454522091951, 2.459018177408351,
    2.426420645530212, 2.395434278007468, 2.365871370113988, 2.337575241335531, 2.310413683695002,
    2.284274059673657, 2.25905957386533, 2.234686395587057, 2.211081408874727, 2.18818043207202,
    2.165926793744841, 2.144270182356261, 2.12316570866979, 2.102573135184999, 2.082456237987725,
    2.062782274503964, 2.04352153665067, 2.024646973372934, 2.006133869958967, 1.987959574123061,
    1.970103260849714, 1.952545729548889, 1.935269228291901, 1.918257300859733, 1.901494653100319,
    1.88496703570287, 1.868661140989543, 1.852564511723088, 1.836665460253385, 1.820952996591006,
    1.80541676421405, 1.79004698259462, 1.77483439558077, 1.759770224894233, 1.744846128108377,
    1.730054160558244, 1.715386740708117, 1.700836618564302, 1.686396846773487, 1.672060754091853,
    1.657821920948209, 1.643674156856984, 1.62961147946468, 1.615628095037134, 1.601718380215278,
    1.587876864884402, 1.574098216016751, 1.560377222359842, 1.546708779853504, 1.533087877667557,
    1.519509584759372, 1.505969036856551, 1.492461423774616, 1.478981976983099, 1.465525957335795,
    1.452088642882218, 1.438665316677462, 1.425251254506863, 1.411841712439761, 1.398431914123607,
    1.38501703772515, 1.371592202419734, 1.358152454322424, 1.344692751745714, 1.331207949657678,
    1.317692783201344, 1.304141850120423, 1.290549591917874, 1.276910273551701, 1.26321796144603,
    1.249466499564335, 1.235649483254483, 1.221760230530964, 1.207791750406759, 1.193736707823774,
    1.179587384654462, 1.165335636155048, 1.150972842138978, 1.136489852003077, 1.121876922572256,
    1.107123647523537, 1.092218876896556, 1.077150624881939, 1.061905963683621, 1.046470900752582,
    1.030830236056457, 1.014967395239301, 0.9988642334806453, 0.9825008035027623, 0.9658550793881325,
    0.9489026254979138, 0.9316161966013559, 0.9139652510088039, 0.8959153525662407, 0.8774274290977179,
    0.8584568431780532, 0.8389522142812097, 0.8188539066833201, 0.7980920606262772, 0.776583987876151,
    0.7542306644345129, 0.7309119106218842, 0.706479611313611, 0.6807479186459074, 0.653478638715046,
    0.624358597309092, 0.5929629424419822, 0.5586921783755228, 0.5206560387251504, 0.4774378372537942,
    0.4265479863033128, 0.3628714310284282, 0.2723208647046797, 0.0,
};

/* Marsaglia's tail method for x > R: exponential proposals, accepted under the normal's shape. */
static double zig_tail(uint64_t s[4])
{
    for (;;) {
        /* 1 - U is in (0, 1], so the logs stay finite. */
        const double a = -log(1.0 - qs_rng_uniform(s)) / kZigR;
        const double b = -log(1.0 - qs_rng_uniform(s));
        if (b + b >= a * a) {
            return kZigR + a;
        }
    }
}

double qs_zig_edge(uint64_t s[4], int i, double u, double x)
{
    for (;;) {
        if (i == 0) {
            return u < 0.0 ? -zig_tail(s) : zig_tail(s);
        }
        /* The wedge: a height uniform in the strip, accepted below f(x) (both over f(x)). */
        const double f0 = exp(-0.5 * (qs_zig_x[i] * qs_zig_x[i] - x * x));
        const double f1 = exp(-0.5 * (qs_zig_x[i + 1] * qs_zig_x[i + 1] - x * x));
        if (f1 + qs_rng_uniform(s) * (f0 - f1) < 1.0 || qs_zig_try(s, &i, &u, &x)) {
            return x;
        }
    }
}

double qs_rng_normal(uint64_t state[4]) { return qs_zig_normal(state); }
