// The amini2025 model from C++: M(q) and the passive accelerations qdd at a state, through
// the model's convenience API (amini2025.h), printed with 17 significant digits.
#include <array>
#include <cstdio>
#include <cstdlib>

#include "amini2025.h"

int main(int argc, char **argv) {
  constexpr int n = AMINI2025_N_COORDINATES;
  if (argc != 1 + 2 * n) {
    std::fprintf(stderr, "usage: %s q[%d] qd[%d]\n", argv[0], n, n);
    return 2;
  }
  std::array<double, n> q{}, qd{}, qdd{};
  for (int i = 0; i < n; ++i) {
    q[i] = std::atof(argv[1 + i]);
    qd[i] = std::atof(argv[1 + n + i]);
  }
  std::array<double, AMINI2025_N_ACTUATED> tau{};
  std::array<double, 3 * AMINI2025_N_POINTS> f{};
  std::array<double, n * n> M{};
  const double *p = amini2025_default_parameter_values;
  if (amini2025_mass_matrix(q.data(), p, M.data()) ||
      amini2025_forward_dynamics(q.data(), qd.data(), tau.data(), f.data(), p, qdd.data())) {
    std::fprintf(stderr, "a model function failed\n");
    return 1;
  }
  std::printf("M\n");
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) std::printf("%s%.17g", j ? " " : "", M[i + j * n]);
    std::printf("\n");
  }
  std::printf("qdd\n");
  for (int i = 0; i < n; ++i) std::printf("%s%.17g", i ? " " : "", qdd[i]);
  std::printf("\n");
  return 0;
}
