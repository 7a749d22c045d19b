/* How another tool uses a biogait model: link the generated C library and call it.
 *
 * Build (what `biogait example` does; MODEL and MODEL_UPPER name the model):
 *   cc -O2 -DMODEL=amini2025 -DMODEL_UPPER=AMINI2025 -DMODEL_HEADER='"amini2025.h"' \
 *      -Igenerated/amini2025 model_example.c generated/amini2025/amini2025.c -lm
 * Run:  ./model_example q_1 ... q_n qd_1 ... qd_n     (rad, m; rad/s, m/s)
 *
 * Prints the mass matrix M(q) and the accelerations qdd = forward_dynamics(q, qd, tau=0,
 * f=0, p) at the model file's parameters, with 17 significant digits, through the model's
 * convenience API: int <model>_<function>(inputs..., outputs...) on plain dense arrays
 * (column-major), sizes <MODEL>_N_*, declared and documented in <model>.h.
 */
#include <stdio.h>
#include <stdlib.h>

#include MODEL_HEADER

#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#define API(function) CAT(CAT(MODEL, _), function)    /* amini2025_mass_matrix */
#define SIZE(what) CAT(CAT(MODEL_UPPER, _N_), what)  /* AMINI2025_N_COORDINATES */

enum { N = SIZE(COORDINATES), N_ACT = SIZE(ACTUATED), N_POINTS = SIZE(POINTS) };

int main(int argc, char **argv) {
  if (argc != 1 + 2 * N) {
    fprintf(stderr, "usage: %s q[%d] qd[%d]\n", argv[0], N, N);
    return 2;
  }
  double q[N], qd[N], tau[N_ACT] = {0}, f[3 * N_POINTS] = {0}, M[N * N], qdd[N];
  for (int i = 0; i < N; ++i) {
    q[i] = atof(argv[1 + i]);
    qd[i] = atof(argv[1 + N + i]);
  }
  const double *p = API(default_parameter_values);
  if (API(mass_matrix)(q, p, M) || API(forward_dynamics)(q, qd, tau, f, p, qdd)) {
    fprintf(stderr, "a model function failed\n");
    return 1;
  }
  printf("M\n");
  for (int i = 0; i < N; ++i) {
    for (int j = 0; j < N; ++j) printf("%s%.17g", j ? " " : "", M[i + j * N]);
    printf("\n");
  }
  printf("qdd\n");
  for (int i = 0; i < N; ++i) printf("%s%.17g", i ? " " : "", qdd[i]);
  printf("\n");
  return 0;
}
