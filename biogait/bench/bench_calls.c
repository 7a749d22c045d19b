/* Per-call time of generated model functions, called in a C loop.
 * Build: cc -O3 -march=native -DMODEL_HEADER='"NAME.h"' -DMODEL_RAW=NAME_casadi_ -I<dir> \
 *           bench_calls.c NAME.c -lm
 * (MODEL_RAW: the prefix of CasADi's calling convention in the generated C.)
 * Run:   ./bench_calls CALLS REPEATS    prints "function median_ns min_ns max_ns" per function.
 * Inputs are random numbers in [-1, 1] (the parameter vector: the model's defaults); one
 * input entry changes slightly between calls so nothing can be cached.
 */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include MODEL_HEADER

/* CasADi's calling convention's types (the model's header keeps its own to itself) */
typedef double casadi_real;
typedef long long int casadi_int;

static double now_ns(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return 1e9 * t.tv_sec + t.tv_nsec;
}

static int compare(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

typedef int (*model_fn)(const casadi_real **, casadi_real **, casadi_int *, casadi_real *, int);
typedef int (*work_fn)(casadi_int *, casadi_int *, casadi_int *, casadi_int *);
typedef const casadi_int *(*sparsity_fn)(casadi_int);
typedef casadi_int (*count_fn)(void);

static void bench(const char *name, model_fn fn, work_fn work, sparsity_fn sp_in,
                  sparsity_fn sp_out, count_fn n_in, count_fn n_out, const casadi_real *p,
                  casadi_int n_p, long calls, int repeats) {
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  const casadi_real **arg = calloc(sz_arg + 1, sizeof(casadi_real *));
  casadi_real **res = calloc(sz_res + 1, sizeof(casadi_real *));
  casadi_int *iw = calloc(sz_iw + 1, sizeof(casadi_int));
  casadi_real *w = calloc(sz_w + 1, sizeof(casadi_real));
  casadi_real *first = NULL;
  for (casadi_int i = 0; i < n_in(); ++i) {
    const casadi_int *s = sp_in(i);
    casadi_int size = s[0] * s[1];
    casadi_real *x = calloc(size + 1, sizeof(casadi_real));
    for (casadi_int k = 0; k < size; ++k) x[k] = 2.0 * rand() / RAND_MAX - 1.0;
    if (size == n_p && i == n_in() - 1)
      for (casadi_int k = 0; k < size; ++k) x[k] = p[k];
    else if (!first)
      first = x;
    arg[i] = x;
  }
  for (casadi_int i = 0; i < n_out(); ++i) {
    const casadi_int *s = sp_out(i);
    res[i] = calloc(s[0] * s[1] + 1, sizeof(casadi_real));
  }
  double *times = calloc(repeats, sizeof(double)), sink = 0;
  for (int r = 0; r < repeats; ++r) {
    double start = now_ns();
    for (long c = 0; c < calls; ++c) {
      first[0] += 1e-12;
      fn(arg, res, iw, w, 0);
      sink += res[0][0];
    }
    times[r] = (now_ns() - start) / calls;
  }
  qsort(times, repeats, sizeof(double), compare);
  printf("%s %.1f %.1f %.1f %g\n", name, times[repeats / 2], times[0], times[repeats - 1],
         sink * 0);
  free(times);
}

#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#define RAW(f) CAT(MODEL_RAW, f)
#define BENCH(f)                                                                       \
  bench(#f, RAW(f), RAW(f##_work), RAW(f##_sparsity_in), RAW(f##_sparsity_out),       \
        RAW(f##_n_in), RAW(f##_n_out), p, n_p, calls, repeats)

int main(int argc, char **argv) {
  long calls = argc > 1 ? atol(argv[1]) : 200000;
  int repeats = argc > 2 ? atoi(argv[2]) : 7;
  const casadi_int *sp = RAW(default_parameters_sparsity_out)(0);
  casadi_int n_p = sp[0] * sp[1];
  casadi_real *p = calloc(n_p, sizeof(casadi_real));
  const casadi_real *no_args[1] = {0};
  casadi_real *out[1] = {p};
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  RAW(default_parameters_work)(&sz_arg, &sz_res, &sz_iw, &sz_w);
  casadi_int *iw = calloc(sz_iw + 1, sizeof(casadi_int));
  casadi_real *w = calloc(sz_w + 1, sizeof(casadi_real));
  RAW(default_parameters)(no_args, out, iw, w, 0);
  BENCH(mass_matrix);
  BENCH(bias);
  BENCH(forward_dynamics);
  return 0;
}
