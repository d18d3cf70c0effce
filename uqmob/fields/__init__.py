"""Random fields for the UQ layer: kernels, Karhunen-Loeve expansions, fields as study parameters.

Generic (nothing here knows about rovers): :mod:`uqmob.fields.kernels` (correlation models),
:mod:`uqmob.fields.kl` (the expansion, its eigen-solvers and truncation),
:mod:`uqmob.fields.random_field` (a field declared in a study and its KL modes as standard normal
parameters). See docs/terrain.md.
"""

from uqmob.fields.kernels import KERNELS, correlation
from uqmob.fields.kl import KLExpansion, kl_expansion
from uqmob.fields.random_field import FieldSpec, RandomField, field_groups, mode_name, parse_field

__all__ = [
    "KERNELS",
    "FieldSpec",
    "KLExpansion",
    "RandomField",
    "correlation",
    "field_groups",
    "kl_expansion",
    "mode_name",
    "parse_field",
]
