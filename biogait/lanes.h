/* biogait/lanes.h: the operations of biogait/lane_codegen.py's emitted C, on BIOGAIT_LANES
 * doubles at once (GCC's vector extension), defined by the emitter before this text.
 * Arithmetic acts on whole vectors; these macros and functions do the rest, lane by lane
 * where the compiler vectorizes the loop or calls the scalar function, in whole vectors
 * where glibc's vector math library has the function. */
#include <math.h>
#include <string.h>
typedef double lanes_t __attribute__((vector_size(8 * BIOGAIT_LANES)));
#define LANEWISE1(fn, a) ({ lanes_t r_, a_ = (a); \
  for (int l_ = 0; l_ < BIOGAIT_LANES; ++l_) r_[l_] = fn(a_[l_]); r_; })
#define LANEWISE2(fn, a, b) ({ lanes_t r_, a_ = (a), b_ = (b); \
  for (int l_ = 0; l_ < BIOGAIT_LANES; ++l_) r_[l_] = fn(a_[l_], b_[l_]); r_; })
#define COMPARE(op, a, b) ({ lanes_t r_, a_ = (a), b_ = (b); \
  for (int l_ = 0; l_ < BIOGAIT_LANES; ++l_) r_[l_] = a_[l_] op b_[l_]; r_; })
#define IF_ELSE_ZERO(c, x) ({ lanes_t r_, c_ = (c), x_ = (x); \
  for (int l_ = 0; l_ < BIOGAIT_LANES; ++l_) r_[l_] = c_[l_] ? x_[l_] : 0; r_; })
#define NOT(a) ({ lanes_t r_, a_ = (a); \
  for (int l_ = 0; l_ < BIOGAIT_LANES; ++l_) r_[l_] = !a_[l_]; r_; })
#define AND(a, b) ({ lanes_t r_, a_ = (a), b_ = (b); \
  for (int l_ = 0; l_ < BIOGAIT_LANES; ++l_) r_[l_] = a_[l_] && b_[l_]; r_; })
#define OR(a, b) ({ lanes_t r_, a_ = (a), b_ = (b); \
  for (int l_ = 0; l_ < BIOGAIT_LANES; ++l_) r_[l_] = a_[l_] || b_[l_]; r_; })
#define SIGN(a) ({ lanes_t r_, a_ = (a); \
  for (int l_ = 0; l_ < BIOGAIT_LANES; ++l_) \
    r_[l_] = a_[l_] < 0 ? -1 : a_[l_] > 0 ? 1 : a_[l_]; \
  r_; })
#define FMAX(a, b) ({ lanes_t r_, a_ = (a), b_ = (b); \
  for (int l_ = 0; l_ < BIOGAIT_LANES; ++l_) \
    r_[l_] = a_[l_] > b_[l_] || b_[l_] != b_[l_] ? a_[l_] : b_[l_]; \
  r_; })
#define FMIN(a, b) ({ lanes_t r_, a_ = (a), b_ = (b); \
  for (int l_ = 0; l_ < BIOGAIT_LANES; ++l_) \
    r_[l_] = a_[l_] < b_[l_] || b_[l_] != b_[l_] ? a_[l_] : b_[l_]; \
  r_; })
/* glibc's vector math library (libmvec) where the lanes fill a register of its ABI:
 * exp, sin and cos of all lanes in one call, to within 4 units in the last place */
#if defined(__AVX512F__) && BIOGAIT_LANES == 8
#define LIBMVEC(fn) _ZGVeN8v_##fn
#elif defined(__AVX2__) && BIOGAIT_LANES == 4
#define LIBMVEC(fn) _ZGVdN4v_##fn
#endif
#ifdef LIBMVEC
lanes_t LIBMVEC(exp)(lanes_t);
lanes_t LIBMVEC(sin)(lanes_t);
lanes_t LIBMVEC(cos)(lanes_t);
/* libmvec's exp takes a slow path, lane by lane, for any lane beyond its range (|x| > 700
 * here), and the contact law's friction bump is exp(-999) outside its window: those lanes
 * go to the scalar exp of biogait/fast_libm.h instead, which returns 0 at once */
static inline lanes_t lanes_exp(lanes_t x) {
  lanes_t safe, r;
  int beyond = 0;
  for (int l = 0; l < BIOGAIT_LANES; ++l) {
    int out = !(fabs(x[l]) <= 700.0);
    beyond |= out;
    safe[l] = out ? 0.0 : x[l];
  }
  r = LIBMVEC(exp)(safe);
  if (beyond)
    for (int l = 0; l < BIOGAIT_LANES; ++l)
      if (!(fabs(x[l]) <= 700.0)) r[l] = exp(x[l]);
  return r;
}
#define LANES_EXP(a) lanes_exp(a)
#define LANES_SIN(a) LIBMVEC(sin)(a)
#define LANES_COS(a) LIBMVEC(cos)(a)
#else
#define LANES_EXP(a) LANEWISE1(exp, a)
#define LANES_SIN(a) LANEWISE1(sin, a)
#define LANES_COS(a) LANEWISE1(cos, a)
#endif
/* tanh as biogait/fast_libm.h's, on all lanes: the odd series below 1/16, else
 * (1 - e) / (1 + e) with e = exp(-2|z|) */
static inline lanes_t lanes_tanh(lanes_t z) {
  lanes_t a, s, series, large, e, r;
  for (int l = 0; l < BIOGAIT_LANES; ++l) a[l] = fabs(z[l]);
  s = z * z;
  series = a * (1.0 + s * (-1.0 / 3 + s * (2.0 / 15 + s * (-17.0 / 315 + s * (62.0 / 2835
           + s * (-1382.0 / 155925 + s * (21844.0 / 6081075)))))));
  e = LANES_EXP(-2.0 * a);
  large = (1.0 - e) / (1.0 + e);
  for (int l = 0; l < BIOGAIT_LANES; ++l)
    r[l] = copysign(a[l] < 0.0625 ? series[l] : a[l] > 19.1 ? 1.0 : large[l], z[l]);
  return r;
}
/* x^0.75 and x^-0.25 (the contact law's) by square roots, as biogait/fast_libm.h's pow */
#define POW_3_4(a) ({ lanes_t r_, a_ = (a); \
  for (int l_ = 0; l_ < BIOGAIT_LANES; ++l_) \
    r_[l_] = a_[l_] >= 0 ? sqrt(a_[l_] * sqrt(a_[l_])) : pow(a_[l_], 0.75); \
  r_; })
#define POW_M1_4(a) ({ lanes_t r_, a_ = (a); \
  for (int l_ = 0; l_ < BIOGAIT_LANES; ++l_) \
    r_[l_] = a_[l_] >= 0 ? 1.0 / sqrt(sqrt(a_[l_])) : pow(a_[l_], -0.25); \
  r_; })
static inline lanes_t lanes_load(const double *p) {
  lanes_t v;
  memcpy(&v, p, sizeof v);
  return v;
}
static inline void lanes_store(double *p, lanes_t v) { memcpy(p, &v, sizeof v); }
static inline lanes_t lanes_fill(double c) {
  lanes_t v;
  for (int l = 0; l < BIOGAIT_LANES; ++l) v[l] = c;
  return v;
}
