"""Non-rigid deformation of the template towards a sample: a family of models (Alg. 1).

Models (``match.method``), each one module registering a :class:`DeformationModel`:

``"none"``     :mod:`~intrashape.deform.identity`, rigid alignment only (the baseline)
``"cpd"``      :mod:`~intrashape.deform.cpd`, coherent point drift (Myronenko and Song 2010)
``"mls"``      :mod:`~intrashape.deform.mls`, affine moving least squares with geodesic
               weights (Eq. 9)
``"contour"``  :mod:`~intrashape.deform.contour`, ordered 2D contours: order-preserving
               matching guiding the MLS map with arc-length weights (Sec. 5.1)
``"outline"``  :mod:`~intrashape.deform.outline`, closed 2D outlines: cyclic
               order-preserving correspondence by descriptors and local rigid motions, with
               its own re-alignment (a reflection included) and partners

:func:`fit_deformation` fits one by name; ``METHODS`` lists them. A new model is one module
here that subclasses :class:`DeformationModel` and is decorated with :func:`register`, plus its
line below.
"""

# Registration order is the order of METHODS (and of the messages that list them).
from intrashape.deform import identity as _identity  # noqa: F401  (registers "none")

# isort: split
from intrashape.deform import cpd as _cpd  # noqa: F401  (registers "cpd")

# isort: split
from intrashape.deform import mls as _mls  # noqa: F401  (registers "mls")

# isort: split
from intrashape.deform import contour as _contour  # noqa: F401  (registers "contour")

# isort: split
from intrashape.deform import outline as _outline  # noqa: F401  (registers "outline")

# isort: split
from intrashape.deform.base import (
    Deformation,
    DeformationModel,
    fit_deformation,
    get_model,
    register,
    registered,
)
from intrashape.deform.contour import fit_contour
from intrashape.deform.cpd import fit_cpd
from intrashape.deform.mls import MLSField, fit_mls, mls_affine, refine_local_rigid

#: Names of the registered models, in registration order.
METHODS = registered()

__all__ = [
    "METHODS",
    "Deformation",
    "DeformationModel",
    "MLSField",
    "fit_contour",
    "fit_cpd",
    "fit_deformation",
    "fit_mls",
    "get_model",
    "mls_affine",
    "refine_local_rigid",
    "register",
    "registered",
]
