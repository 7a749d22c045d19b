/* The closed loop's driver (controller/update_loop.py): calls control_period, the CasADi
 * function of one control period that is generated above this text in the same file,
 * once per control update, and stops at the first update that starts from a fall.
 *
 * Every array is column-major with one column per update: times (1), samples (the
 * reference's samples that one period reads), and the outputs states (the state after the
 * update), tau, wrenches, balance (P_u) and phase (the weights), those four computed at the
 * update's start. A fall is a start state that is not finite, whose pelvis tilt
 * (x[tilt_index], rad) leaves [tilt_low, tilt_high], or whose pelvis height
 * (x[height_index], m) is below min_height; or torques that are not finite.
 *
 * Returns the updates done before the fall (updates if none): their outputs are written,
 * the others are not. -1 if the work vectors cannot be allocated, -2 if control_period
 * fails. */
#include <math.h>
#include <stdlib.h>

static casadi_int dense_size_out(casadi_int i) {
  const casadi_int *pattern = control_period_sparsity_out(i);
  return pattern[0] * pattern[1];
}

static casadi_int dense_size_in(casadi_int i) {
  const casadi_int *pattern = control_period_sparsity_in(i);
  return pattern[0] * pattern[1];
}

static int all_finite(const casadi_real *values, casadi_int n) {
  for (casadi_int i = 0; i < n; ++i)
    if (!isfinite(values[i])) return 0;
  return 1;
}

long long biogait_run_updates(long long updates, const double *x0, const double *times,
                              const double *c, const double *samples, const double *p,
                              const double *push, long long tilt_index,
                              long long height_index, double tilt_low, double tilt_high,
                              double min_height, double *states, double *tau,
                              double *wrenches, double *balance, double *phase) {
  casadi_int n_arg, n_res, n_iw, n_w;
  if (control_period_work(&n_arg, &n_res, &n_iw, &n_w)) return -1;
  const casadi_real **arg = malloc(sizeof(casadi_real *) * (size_t)n_arg);
  casadi_real **res = malloc(sizeof(casadi_real *) * (size_t)n_res);
  casadi_int *iw = malloc(sizeof(casadi_int) * (size_t)(n_iw > 0 ? n_iw : 1));
  casadi_real *w = malloc(sizeof(casadi_real) * (size_t)(n_w > 0 ? n_w : 1));
  if (!arg || !res || !iw || !w) {
    free(arg); free(res); free(iw); free(w);
    return -1;
  }
  const casadi_int nx = dense_size_out(0), ntau = dense_size_out(1);
  const casadi_int nf = dense_size_out(2), nb = dense_size_out(3), nph = dense_size_out(4);
  const casadi_int ns = dense_size_in(3);
  const double *x = x0;
  long long k;
  for (k = 0; k < updates; ++k) {
    if (!all_finite(x, nx) || x[tilt_index] < tilt_low || x[tilt_index] > tilt_high
        || x[height_index] < min_height)
      break;
    arg[0] = x;
    arg[1] = times + k;
    arg[2] = c;
    arg[3] = samples + k * ns;
    arg[4] = p;
    arg[5] = push;
    res[0] = states + k * nx;
    res[1] = tau + k * ntau;
    res[2] = wrenches + k * nf;
    res[3] = balance + k * nb;
    res[4] = phase + k * nph;
    if (control_period(arg, res, iw, w, 0)) {
      k = -2;
      break;
    }
    if (!all_finite(tau + k * ntau, ntau)) break;
    x = states + k * nx;
  }
  free(arg); free(res); free(iw); free(w);
  return k;
}
