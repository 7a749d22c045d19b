
/* biogait/fast_libm.h: faster stand-ins for libm's tanh, pow and exp, inserted after
 * <math.h> into CasADi's generated C by biogait.clib.compile_casadi(fast_libm=True).
 * glibc's tanh and pow take 30-40 ns a call, exp about 11 and an inlined sqrt about 1;
 * the contact law calls them for every sphere at every stage of every step.
 *
 * biogait_tanh(z), given z's sign: for |z| < 1/16 its odd Taylor series to z^13 (the next
 * term is below 1e-19 of the sum), else (1 - e) / (1 + e) with e = exp(-2|z|); within
 * 3 units in the last place of tanh everywhere (tested), without overflow.
 * biogait_pow(x, y): the contact law's exponents by square roots, x^0.75 = sqrt(x sqrt(x))
 * and x^-0.25 = 1 / sqrt(sqrt(x)); any other exponent (or a negative x) goes to pow.
 * Both skip the call where its value is known: tanh is +-1 to the last bit above |z| = 19.1,
 * and exp is 0 below x = -746 (biogait_exp, libm's exp elsewhere), as for the contact law's
 * spheres in the air and the bump of its friction's smooth minimum outside its window. */
static inline double biogait_tanh(double z) {
  double a = fabs(z), t;
  if (a > 19.1) return copysign(1.0, z); /* tanh rounds to 1 (its 1 - e below 2^-54) */
  if (a < 0.0625) {
    double s = z * z;
    t = a * (1.0 + s * (-1.0 / 3 + s * (2.0 / 15 + s * (-17.0 / 315 + s * (62.0 / 2835
          + s * (-1382.0 / 155925 + s * (21844.0 / 6081075)))))));
  } else {
    double e = exp(-2.0 * a);
    t = (1.0 - e) / (1.0 + e);
  }
  return copysign(t, z);
}

static inline double biogait_pow(double x, double y) {
  if (x >= 0.0 && y == 0.75) return sqrt(x * sqrt(x));
  if (x >= 0.0 && y == -0.25) return 1.0 / sqrt(sqrt(x));
  return pow(x, y);
}

/* exp(x) rounds to 0 below x = -745.14: the bump of the contact law's smooth minimum is
 * exp(-999) outside its window, almost always */
static inline double biogait_exp(double x) { return x < -746.0 ? 0.0 : exp(x); }

#define tanh biogait_tanh
#define exp biogait_exp
#define pow biogait_pow
