"""Write ``tests/data/default_optimum.csv``: the decision vector and Ipopt's multipliers at
the end of the default ``biogait optimize`` solve (mesh 50, the baseline's guess), which
``test_default_optimum.py`` checks to be a KKT point of today's NLP. Rerun it after a change
to the NLP's objective, constraints or bounds:

    python tests/store_default_optimum.py

The file's rows: ``variable,i,value,multiplier`` for every decision variable (z in the
order of :class:`biogait.optimize.layout.Layout`; the multiplier is Ipopt's λ_x, CasADi's
sign: positive on an upper bound) and ``constraint,i,,multiplier`` for every constraint
(λ_g); the header's comment lines give J, the status and the iterations.
"""

from __future__ import annotations

import sys
from pathlib import Path

from biogait.atomic import write_text_atomically
from biogait.optimize.pipeline import OptimizeSettings, co_optimize, load_inputs

STORED_OPTIMUM = Path(__file__).parent / "data" / "default_optimum.csv"


def main() -> int:
    settings = OptimizeSettings()
    result = co_optimize(settings, load_inputs(settings))
    solution, problem = result.solution, result.problem
    if not solution.success:
        print(f"the default solve ended at {solution.status}: nothing written", file=sys.stderr)
        return 1
    z = problem.pack(solution.states, solution.controller.vector(),
                     solution.controller.reference)
    lam_g, lam_x = solution.multipliers
    lines = [f"# the default `biogait optimize` solve: {solution.status} after "
             f"{solution.iterations} iterations, J = {solution.objective!r} (regularization "
             f"{solution.regularization!r})",
             "kind,i,value,multiplier"]
    lines += [f"variable,{i},{float(value)!r},{float(m)!r}"
              for i, (value, m) in enumerate(zip(z, lam_x))]
    lines += [f"constraint,{i},,{float(m)!r}" for i, m in enumerate(lam_g)]
    write_text_atomically(STORED_OPTIMUM, "\n".join(lines) + "\n")
    print(f"wrote {STORED_OPTIMUM}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
