"""Boundary-value problems, one module each: geometry + conditions + loading + observables.

The contract is :mod:`fenicsgran.problems.base` (:class:`~fenicsgran.problems.base.Problem`,
:class:`~fenicsgran.problems.base.SolidProblem`); each module ends with its
:class:`~fenicsgran.problems.spec.ProblemSpec` ``SPEC``.  The registry of problems by name
is :data:`fenicsgran.registry.PROBLEMS`; importing this package imports no problem.
"""
