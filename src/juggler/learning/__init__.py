"""Task-level learners: refine the robot's aim from its own per-hit records.

Every learner proposes ``aim = target - Δaim(state)`` and learns ``Δaim`` from
``HitRecord``s (see ``base`` for the contract). One module per learner:

- ``no_learning``  ``NoLearner``, "none": aim = target.
- ``constant``     ``ConstantCorrectionLearner``, "constant": the paper's equations 4-6.
- ``lookup``       ``LookupTableLearner``, "lookup": a per-cell table over the paddle.
- ``polynomial``   ``PolynomialStateLearner``, "polynomial": equation 7, quadratic surfaces.
- ``schedule``     ``ByHitIndex``, "by_hit_index": one learner for hit 1, one for the rest.
- ``newton``       ``NewtonCorrectionLearner``, "newton": eq. 6 scaled by (∂result/∂aim)⁻¹.
- ``lwr``          ``LocallyWeightedRegressionLearner``, "lwr": local linear fits, LOO widths.
- ``rls``          ``RecursiveLeastSquaresLearner``, "rls": online, with forgetting.
- ``gp``           ``GaussianProcessLearner``, "gp": Gaussian processes, cautious where unsure.
- ``sweet_spot``   ``SweetSpotLearner``, "sweetspot": a base learner landing on the sweet spot.

``features`` chooses state variables by cross-validation (``features="auto"``), ``stability``
gives the spectral radius of the iterative learners' error dynamics and a step rule.

``records`` holds the data types, ``maps`` the paddle grid and the paper's Figure 5 error map,
``registry`` the learners by name or import path.
"""

from juggler.learning.base import ContractError, Learner, NotFittedError, TooFewRecordsError
from juggler.learning.constant import ConstantCorrectionLearner
from juggler.learning.gp import GaussianProcessLearner
from juggler.learning.lookup import LookupTableLearner
from juggler.learning.lwr import LocallyWeightedRegressionLearner
from juggler.learning.maps import ErrorMap, cell_edges, cell_index, mean_error_map
from juggler.learning.newton import NewtonCorrectionLearner
from juggler.learning.no_learning import NoLearner
from juggler.learning.polynomial import (
    COMPONENTS,
    TERMS,
    PolynomialStateLearner,
    coefficient_of_determination,
    state_features,
)
from juggler.learning.records import HitRecord, HitState
from juggler.learning.registry import (
    LEARNERS,
    LearnerSpecError,
    describe_learner,
    learner_catalogue,
    learner_class,
    learner_from_description,
    make_learner,
    parse_params,
)
from juggler.learning.rls import RecursiveLeastSquaresLearner
from juggler.learning.schedule import ByHitIndex
from juggler.learning.sweet_spot import SweetSpotLearner

__all__ = [
    "COMPONENTS",
    "LEARNERS",
    "TERMS",
    "ByHitIndex",
    "ConstantCorrectionLearner",
    "ContractError",
    "ErrorMap",
    "GaussianProcessLearner",
    "HitRecord",
    "HitState",
    "Learner",
    "LearnerSpecError",
    "LocallyWeightedRegressionLearner",
    "LookupTableLearner",
    "NewtonCorrectionLearner",
    "NoLearner",
    "NotFittedError",
    "PolynomialStateLearner",
    "RecursiveLeastSquaresLearner",
    "SweetSpotLearner",
    "TooFewRecordsError",
    "cell_edges",
    "cell_index",
    "coefficient_of_determination",
    "describe_learner",
    "learner_catalogue",
    "learner_class",
    "learner_from_description",
    "make_learner",
    "mean_error_map",
    "parse_params",
    "state_features",
]
