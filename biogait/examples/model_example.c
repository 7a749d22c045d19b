/* How another tool uses a biogait model: link the generated C library and call it.
 *
 * Build (what `biogait example` does):
 *   cc -O2 -DMODEL_HEADER='"amini2025.h"' -Igenerated/amini2025 model_example.c \
 *      generated/amini2025/amini2025.c -lm -o model_example
 * Run:  ./model_example q_1 ... q_n qd_1 ... qd_n     (rad, m; rad/s, m/s)
 *
 * Prints the mass matrix M(q) and the accelerations qdd = forward_dynamics(q, qd, tau=0,
 * f=0, p) at the model file's parameters, with 17 significant digits. Every function of
 * the model follows CasADi's C API: int f(const double **arg, double **res, long long *iw,
 * double *w, int mem), with work sizes from f_work() and dense column-major arrays.
 */
#include <stdio.h>
#include <stdlib.h>

#include MODEL_HEADER

/* Dense size (rows * columns) of input or output i of a function, from its sparsity. */
static casadi_int dense_size(const casadi_int *sparsity) { return sparsity[0] * sparsity[1]; }

/* Call a generated function with arrays for all its inputs and outputs. */
#define CALL(fn, args, results)                                                        \
  do {                                                                                 \
    casadi_int sz_arg, sz_res, sz_iw, sz_w;                                            \
    fn##_work(&sz_arg, &sz_res, &sz_iw, &sz_w);                                        \
    casadi_int *iw = malloc(sizeof(casadi_int) * (sz_iw + 1));                         \
    casadi_real *w = malloc(sizeof(casadi_real) * (sz_w + 1));                         \
    if (fn(args, results, iw, w, 0)) {                                                 \
      fprintf(stderr, #fn " failed\n");                                                \
      return 1;                                                                        \
    }                                                                                  \
    free(iw);                                                                          \
    free(w);                                                                           \
  } while (0)

int main(int argc, char **argv) {
  casadi_int n = dense_size(mass_matrix_sparsity_in(0));
  casadi_int n_act = dense_size(forward_dynamics_sparsity_in(2));
  casadi_int n_wrench = dense_size(forward_dynamics_sparsity_in(3));
  casadi_int n_par = dense_size(mass_matrix_sparsity_in(1));
  if (argc != 1 + 2 * n) {
    fprintf(stderr, "usage: %s q[%lld] qd[%lld]\n", argv[0], (long long)n, (long long)n);
    return 2;
  }
  casadi_real *q = calloc(n, sizeof(casadi_real)), *qd = calloc(n, sizeof(casadi_real));
  for (casadi_int i = 0; i < n; ++i) {
    q[i] = atof(argv[1 + i]);
    qd[i] = atof(argv[1 + n + i]);
  }
  casadi_real *p = calloc(n_par, sizeof(casadi_real));
  casadi_real *tau = calloc(n_act, sizeof(casadi_real));
  casadi_real *f = calloc(n_wrench, sizeof(casadi_real));
  casadi_real *M = calloc(n * n, sizeof(casadi_real));
  casadi_real *qdd = calloc(n, sizeof(casadi_real));

  const casadi_real *no_args[1] = {0};
  casadi_real *p_out[1] = {p};
  CALL(default_parameters, no_args, p_out);

  const casadi_real *m_args[2] = {q, p};
  casadi_real *m_out[1] = {M};
  CALL(mass_matrix, m_args, m_out);

  const casadi_real *fd_args[5] = {q, qd, tau, f, p};
  casadi_real *fd_out[1] = {qdd};
  CALL(forward_dynamics, fd_args, fd_out);

  printf("M\n");
  for (casadi_int i = 0; i < n; ++i) {
    for (casadi_int j = 0; j < n; ++j) printf("%s%.17g", j ? " " : "", M[i + j * n]);
    printf("\n");
  }
  printf("qdd\n");
  for (casadi_int i = 0; i < n; ++i) printf("%s%.17g", i ? " " : "", qdd[i]);
  printf("\n");
  free(q); free(qd); free(p); free(tau); free(f); free(M); free(qdd);
  return 0;
}
