/* The batched closed loop's driver (controller/batch_loop.py): calls control_period_lanes,
 * one control period of BIOGAIT_LANES runs side by side (biogait/lane_codegen.py, emitted
 * above this text in the same file), once per control update, and stops each run at the
 * first update that starts from its fall, as the single run's driver (update_loop.c) does.
 *
 * Per-run inputs are lane-interleaved, BIOGAIT_LANES doubles per value (value j of run l
 * at [j * BIOGAIT_LANES + l]): x0 (2n), c and push (force N, start s, stop s), and the
 * reference's samples of one period (ns: the samples of one update, column-major), one
 * block per update (update k's at k * ns * BIOGAIT_LANES); or, if shared_samples, one set
 * for every run (update k's at k * ns). Shared by the runs: times (one per update) and p.
 * The outputs are run after run, update after update (value j of update k of run l at
 * [(l * updates + k) * size + j]). A fall is a start state that is not finite,
 * whose pelvis tilt (x[tilt_index], rad) leaves [tilt_low, tilt_high], or whose pelvis
 * height (x[height_index], m) is below min_height; or torques that are not finite. A run
 * that has fallen is held at its last state, and its outputs are no longer written.
 *
 * done[l] is set to the updates run l did before its fall (updates if none). Returns 0, or
 * -1 if the work vectors cannot be allocated. */
#include <stdlib.h>

static casadi_int lanes_nnz_in(casadi_int i) {
  const casadi_int *pattern = control_period_sparsity_in(i);
  return pattern[0] * pattern[1];
}

static casadi_int lanes_nnz_out(casadi_int i) {
  const casadi_int *pattern = control_period_sparsity_out(i);
  return pattern[0] * pattern[1];
}

static int lane_finite(const double *values, casadi_int n, int lane) {
  for (casadi_int i = 0; i < n; ++i)
    if (!isfinite(values[i * BIOGAIT_LANES + lane])) return 0;
  return 1;
}

long long biogait_run_batch(long long updates, const double *x0, const double *times,
                            const double *c, const double *samples, long long shared_samples,
                            const double *p, const double *push, long long tilt_index,
                            long long height_index, double tilt_low, double tilt_high,
                            double min_height, double *states, double *tau, double *wrenches,
                            double *balance, double *phase, long long *done) {
  enum { L = BIOGAIT_LANES };
  const casadi_int nx = lanes_nnz_out(0), ntau = lanes_nnz_out(1), nf = lanes_nnz_out(2);
  const casadi_int nb = lanes_nnz_out(3), nph = lanes_nnz_out(4);
  const casadi_int ns = lanes_nnz_in(3), np = lanes_nnz_in(4);
  double *x = malloc(sizeof(double) * (size_t)(nx * L));
  double *t = malloc(sizeof(double) * L);
  double *pl = malloc(sizeof(double) * (size_t)(np * L));
  double *s = malloc(sizeof(double) * (size_t)(ns * L));
  double *scratch = malloc(sizeof(double) * (size_t)((nx + ntau + nf + nb + nph) * L));
  if (!x || !t || !pl || !s || !scratch) {
    free(x); free(t); free(pl); free(s); free(scratch);
    return -1;
  }
  for (casadi_int j = 0; j < nx * L; ++j) x[j] = x0[j];
  for (casadi_int j = 0; j < np; ++j)
    for (int l = 0; l < L; ++l) pl[j * L + l] = p[j];
  int running[L], live = L;
  for (int l = 0; l < L; ++l) {
    running[l] = 1;
    done[l] = updates;
  }
  for (long long k = 0; k < updates && live; ++k) {
    for (int l = 0; l < L; ++l)
      if (running[l] && (!lane_finite(x, nx, l) || x[tilt_index * L + l] < tilt_low
                         || x[tilt_index * L + l] > tilt_high
                         || x[height_index * L + l] < min_height)) {
        running[l] = 0;
        done[l] = k;
        --live;
      }
    if (!live) break;
    for (int l = 0; l < L; ++l) t[l] = times[k];
    if (shared_samples)
      for (casadi_int j = 0; j < ns; ++j)
        for (int l = 0; l < L; ++l) s[j * L + l] = samples[k * ns + j];
    double *out[5] = {scratch, scratch + nx * L, scratch + (nx + ntau) * L,
                      scratch + (nx + ntau + nf) * L, scratch + (nx + ntau + nf + nb) * L};
    const double *arg[6] = {x, t, c, shared_samples ? s : samples + k * ns * L, pl, push};
    control_period_lanes(arg, out);
    const casadi_int sizes[5] = {nx, ntau, nf, nb, nph};
    double *records[5] = {states, tau, wrenches, balance, phase};
    for (int l = 0; l < L; ++l) {
      if (!running[l]) continue;
      if (!lane_finite(out[1], ntau, l)) {
        running[l] = 0;
        done[l] = k;
        --live;
        continue;
      }
      for (int o = 0; o < 5; ++o)
        for (casadi_int j = 0; j < sizes[o]; ++j)
          records[o][((long long)l * updates + k) * sizes[o] + j] = out[o][j * L + l];
      for (casadi_int j = 0; j < nx; ++j) x[j * L + l] = out[0][j * L + l];
    }
  }
  free(x); free(t); free(pl); free(s); free(scratch);
  return 0;
}
