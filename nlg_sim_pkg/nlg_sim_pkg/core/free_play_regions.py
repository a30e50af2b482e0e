"""The three regions of the free-play model (Eq. 24) and the two linear gears it is made of.

    GAP    |theta| < theta_fp:  no torsional spring: the in-gap gear (Torsion.IN_GAP, K_theta = 0)
    PLUS   theta >= theta_fp:   the engaged gear (Torsion.LINEAR) pushed by +K_theta theta_fp
    MINUS  theta <= -theta_fp:  the same matrix, pushed by -K_theta theta_fp

The exact flow (affine_flow.py), the exact sweeps (piecewise.py) and the stability and cycle tools
share this numbering and build the two gears here, from every field of the free-play model (its
parameters, wheels and equation form).
"""

from __future__ import annotations

from .gear_model import GearModel, Torsion

GAP, PLUS, MINUS = 0, 1, 2  # PLUS and MINUS share A_lin


def in_gap(model: GearModel) -> GearModel:
    """The gear inside the gap (K_theta = 0), otherwise `model`."""
    return GearModel(model.params, model.wheels, Torsion.IN_GAP, model.equations)


def engaged(model: GearModel) -> GearModel:
    """The gear in contact (the linear torsion spring), otherwise `model`."""
    return GearModel(model.params, model.wheels, Torsion.LINEAR, model.equations)


def kinds_of(model: GearModel) -> tuple[GearModel, GearModel]:
    """(in-gap, engaged) gears of a free-play model."""
    return in_gap(model), engaged(model)
