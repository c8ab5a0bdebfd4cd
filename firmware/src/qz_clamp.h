/* One clamp for the core, inlined where the hot loops call it (a public header holds no function
 * bodies: cffi reads those as they are). NaN passes through, as every caller relies on. */
#ifndef QZ_CLAMP_H
#define QZ_CLAMP_H

static inline float qz_clampf(float v, float lo, float hi) { return v < lo ? lo : (v > hi ? hi : v); }

#endif
