"""Constitutive models, one module each, on the contract of :mod:`fenicsgran.materials.base`.

* :mod:`~fenicsgran.materials.nikolaevskii` — Perzyna-regularized Nikolaevskii cone (small strain);
* :mod:`~fenicsgran.materials.hencky_cone` — Kelvin–Voigt/Stokes + Mises–Schleicher cone on
  Hencky's strain (finite strain);
* shared pieces: :mod:`~fenicsgran.materials.cone` (Drucker–Prager return),
  :mod:`~fenicsgran.materials.log_strain` (Hencky strain of a general F),
  :mod:`~fenicsgran.materials.ops` (UFL/numpy tensor backends),
  :mod:`~fenicsgran.materials.point` (numpy material-point driver).

The registry of models by name is :data:`fenicsgran.registry.MODELS`; importing this
package imports no model.
"""
