"""The gait problem: one periodic walking cycle of the model, with no controller in it.

* :mod:`.problem`: what is asked, apart from how it is solved: model, human data, ground,
  objective weights, the normative contact pattern, the speed band, the energy measure's
  smoothing stages (:class:`~.problem.GaitProblem`).
* :mod:`.terms`: the objective's terms, one registry: each term's integrand, weight key,
  unit and report name.
* :mod:`.points`: everything nonlinear at one collocation point (the inverse dynamics'
  base rows and the integrands), with its derivatives, compiled to C.
* :mod:`.transcription`: the Radau collocation of a problem (mesh, degree, the decision
  vector's order, the NLP and its exact derivatives).
* :mod:`.solve`: Ipopt over the smoothing stages, and the result.
* :mod:`.guess`: a cycle of a controller's simulation as the starting point.
"""
