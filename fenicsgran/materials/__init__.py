"""Constitutive models, one module each; :data:`MODELS` maps a model name to its class.

A model class has a ``config`` dataclass (the ``[material]`` keys), a
``history`` dict (name -> shape of each quadrature-point history variable) and
an ``update(...)`` written against :mod:`fenicsgran.materials.ops`, so that the
same update builds the UFL residual and runs in the numpy material-point driver.
"""
from .hencky_cone import HenckyCone
from .nikolaevskii import NikolaevskiiPerzyna

MODELS = {cls.name: cls for cls in (NikolaevskiiPerzyna, HenckyCone)}
