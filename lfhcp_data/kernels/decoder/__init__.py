"""The differentiable decoder d: hallucinated obstacles in, the Ego-Planner plan out (docs/method.md section 3).

``decode.solve`` minimises the public code's convex, piecewise-quadratic objective exactly and in
batch (semi-smooth Newton on the free control points) and differentiates the minimiser implicitly.
The modules, in the order the data flows: ``params`` (its numbers), ``terms`` (the obstacle terms
d, p, clr and which are on), ``objective`` (f, its gradient and its band Hessian), ``linalg``
(batched band Cholesky), ``line_search`` (the exact step along a Newton direction), ``newton`` (the
batched iteration), ``implicit`` (the autograd Function), ``decode`` (the entry point) and
``synthetic`` (random problems for tests and benchmarks). Nothing is imported here, so the
parameters load without torch.
"""
