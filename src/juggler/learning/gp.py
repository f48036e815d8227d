"""Gaussian-process regression of the needed correction, with a safer aim where it is unsure.

For each component ``c`` of the correction, a Gaussian process over the scaled chosen state
variables ``z`` (:mod:`juggler.learning.features`; Rasmussen & Williams 2006, ch. 2 and 5),
fitted with scikit-learn's ``GaussianProcessRegressor`` to ``v_i = result_i - aim_i`` (m) of
the hits predicted on the paddle's face (:func:`juggler.learning.features.on_face`):

    v_c(z) = m_c + f_c(z) + noise,   f_c ~ GP(0, s_c² exp(-Σ_j (z_j - z'_j)² / (2 ℓ_cj²))),
    noise ~ N(0, σ_c²)

with the mean ``m_c`` the records' mean (the GP sees the data scaled by their standard
deviation), and ``s_c``, ``ℓ_c``, ``σ_c`` by maximum marginal likelihood. The posterior gives
the mean ``μ_c(q)`` and the latent standard deviation ``sd_c(q)`` (noise excluded).

The **fallback rule**: where the posterior is unsure, shrink the state-dependent part toward
the constant correction ``m_c`` (the paper's constant learner's fixed point, which every hit
informs):

    r_c(q)       = sd_c(q) / s_c                       0 at the data, 1 far from it
    λ_c(q)       = clip((1 - r_c) / (1 - τ), 0, 1)     τ = ``uncertain_ratio``
    Δaim_c(q)    = m_c + λ_c(q) (μ_c(q) - m_c),        aim = target - Δaim(q)

so the GP's own answer is used where ``sd <= τ s``, and the constant correction where the
posterior is as unsure as the prior.

State variables: a list, or ``"auto"``: forward selection by the summed leave-one-out error,
in closed form for a GP (R&W eq. 5.12: ``v_i - μ_{-i} = [K⁻¹ y]_i / [K⁻¹]_ii``), with the
hyperparameters refitted for each candidate set. ``update`` re-selects and refits them when
the records have grown by a quarter since the last time, and otherwise recomputes the
posterior with the kernel kept.

Cost: a GP is cubic in its records, and online learning refits the posterior after every
hit. Measured (features x, y, one BLAS thread): 12 ms an update at 200 records, 27 ms at 500,
121 ms at 1000, beside the 17-27 ms of CPU a hit itself costs on lab1989 (``juggler bench``);
a re-selection with ``"auto"`` costs far more. It suits practice of a few hundred hits (the
comparisons here use 25-210), not online sessions of thousands.
"""

from __future__ import annotations

import importlib.util
import warnings
from collections.abc import Sequence
from typing import Any, ClassVar, Self

import numpy as np
from numpy.typing import ArrayLike

from juggler.learning import features as F
from juggler.learning.memory import MemoryLearner
from juggler.learning.records import HitRecord, HitState
from juggler.validation import int_parameter, positive_float_parameter

NEEDS_SCIKIT_LEARN = "the gp learner needs scikit-learn: pip install 'juggler[gp]'"


def require_scikit_learn() -> None:
    """Raise ImportError, saying which extra to install, if scikit-learn is missing.

    Called when the learner is built, so that a command refuses it at once: scikit-learn is
    first imported at the first fit, which in a sweep is minutes later, in a worker.
    """
    if importlib.util.find_spec("sklearn") is None:
        raise ImportError(NEEDS_SCIKIT_LEARN)


def _regressor(n_features: int, kernel: Any = None):
    # Imported here: scikit-learn is needed by this learner only (the extra juggler[gp]).
    try:
        from sklearn.gaussian_process import GaussianProcessRegressor
        from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel
    except ImportError:
        raise ImportError(NEEDS_SCIKIT_LEARN) from None

    if kernel is not None:
        return GaussianProcessRegressor(kernel=kernel, optimizer=None)
    if n_features == 0:  # no state: the constant correction, the records' mean, plus noise
        kernel = (ConstantKernel(1e-6, "fixed") * RBF(1.0, "fixed")
                  + WhiteKernel(1.0, (1e-6, 1e2)))
    else:
        kernel = (ConstantKernel(0.5, (1e-4, 1e2))
                  * RBF(np.ones(n_features), (0.05, 100.0))
                  + WhiteKernel(0.5, (1e-6, 1e2)))
    return GaussianProcessRegressor(kernel=kernel, random_state=0)


def _inputs(z: np.ndarray, names: Sequence[str]) -> np.ndarray:
    """The GP's inputs: the chosen scaled variables; one zero column when none is chosen (a
    GP over no state is a constant correction; scikit-learn needs a column)."""
    if not names:
        return np.zeros((z.shape[0], 1))
    return z[:, F.columns(names)]


def _signal_noise(gp) -> tuple[float, float]:
    """Prior latent variance ``s²`` and noise variance ``σ²``, normalised units."""
    params = gp.kernel_.get_params()
    signal = next(v for k, v in params.items() if k.endswith("constant_value"))
    noise = next(v for k, v in params.items() if k.endswith("noise_level"))
    return float(signal), float(noise)


def _leave_one_out(gp) -> np.ndarray:
    """Leave-one-out residuals of a GP fitted to normalised data: ``[K⁻¹ y]_i / [K⁻¹]_ii``."""
    from scipy.linalg import cho_solve

    k_inv = cho_solve((gp.L_, True), np.eye(gp.L_.shape[0]))
    return np.ravel(gp.alpha_) / np.diag(k_inv)


def _normalise(v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(y, m, s)``: each column's mean ``m`` and standard deviation ``s`` (m; at least
    1e-9 m), and ``y = (v - m) / s``, the data the GPs see."""
    mean = v.mean(axis=0)
    scale = np.maximum(v.std(axis=0), 1e-9)
    return (v - mean) / scale, mean, scale


class GaussianProcessLearner(MemoryLearner):
    """One GP per correction component over the state, shrunk to the constant where unsure.

    Parameters
    ----------
    features
        ``"auto"`` (chosen by cross-validation) or a list of names from
        ``features.CANDIDATES``: x, y, vx, vy, vz, first.
    min_records
        Records needed before proposing, ``>= 3``.
    uncertain_ratio
        ``τ`` in (0, 1): the posterior-to-prior standard deviation above which the aim is
        shrunk toward the constant correction.

    Attributes
    ----------
    selected_features_ : list of str
    cv_error_ : float
        Leave-one-out mean squared error, summed over x, y, z (m²), at the last selection.
    regressors_ : list
        The three fitted ``GaussianProcessRegressor``s (x, y, z), on normalised data; empty
        before fitting.
    means_, scales_ : numpy.ndarray, shape (3,)
        Mean and standard deviation of the needed corrections (m): ``means_`` is the
        constant correction of the fallback rule.
    n_samples_ : int
    """

    name: ClassVar[str] = "gp"

    def __init__(self, *, features: str | Sequence[str] = "auto", min_records: int = 10,
                 uncertain_ratio: float = 0.5) -> None:
        require_scikit_learn()
        self.features = F.check_features(features, "gp")
        self.min_records = int_parameter("min_records", min_records, minimum=3)
        ratio = positive_float_parameter("uncertain_ratio", uncertain_ratio)
        if not ratio < 1.0:
            raise ValueError(f"The 'uncertain_ratio' parameter must be in (0, 1). Got "
                             f"{uncertain_ratio!r} instead.")
        self.uncertain_ratio = ratio
        self.reset()

    def propose_aim(self, target: ArrayLike, state: HitState) -> np.ndarray:
        """Return ``target - Δaim(state)`` (m), shape (3,), with the fallback rule."""
        self._check_state(state)
        return self._check_target(target) - self.correction_at(state)

    def predict(self, state: HitState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(μ, sd, s)`` at ``state`` (m), each shape (3,): posterior mean of the needed
        correction, its latent standard deviation, and the prior latent standard deviation.

        Raises
        ------
        NotFittedError
            Before ``min_records`` hits.
        """
        if not self.is_fitted:
            raise self._not_fitted(f"at least {self.min_records} hits")
        query = _inputs(F.state_matrix([state]), self.selected_features_)
        mean, latent, prior = np.empty(3), np.empty(3), np.empty(3)
        for c, gp in enumerate(self.regressors_):
            mu, sd = gp.predict(query, return_std=True)
            scale = self.scales_[c]
            signal, noise = _signal_noise(gp)
            mean[c] = self.means_[c] + scale * float(np.ravel(mu)[0])
            latent[c] = scale * np.sqrt(max(float(np.ravel(sd)[0]) ** 2 - noise, 0.0))
            prior[c] = scale * np.sqrt(signal)
        return mean, latent, prior

    def correction_at(self, state: HitState) -> np.ndarray:
        """``Δaim(state)`` (m), shape (3,), after the fallback rule."""
        mean, latent, prior = self.predict(state)
        constant = self.means_
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(prior > 0.0, latent / prior, 1.0)
        weight = np.clip((1.0 - ratio) / (1.0 - self.uncertain_ratio), 0.0, 1.0)
        return constant + weight * (mean - constant)

    def reset(self) -> Self:
        """Forget every hit and fitted GP; return ``self``."""
        self.records_: list[HitRecord] = []
        self.selected_features_: list[str] = ([] if self.features == "auto"
                                              else list(self.features))
        self.cv_error_ = float("nan")
        self.regressors_: list[Any] = []
        self.means_ = np.full(3, np.nan)
        self.scales_ = np.full(3, np.nan)
        self.n_samples_ = 0
        self.tuned_at_ = 0
        return self

    @property
    def is_fitted(self) -> bool:
        """Whether the GPs have been fitted to ``min_records`` hits."""
        return self.n_samples_ > 0

    # ------------------------------------------------------------------ internals
    def _fit(self, names: list[str]) -> tuple[list[Any], float, np.ndarray]:
        """The three GPs on ``names``, their summed leave-one-out error (m²) and each
        record's share of it ``(n,)`` (its left-out squared error summed over components)."""
        from sklearn.exceptions import ConvergenceWarning
        from threadpoolctl import threadpool_limits

        z, v = F.training_data(self.records_)
        zs = _inputs(z, names)
        y, _, scale = _normalise(v)
        regressors, error, shares = [], 0.0, np.zeros(len(zs))
        # One thread: these matrices are small, and threads fighting over shared cores made
        # a fit 10-20 times slower. A hyperparameter at its bound (a variable the data say
        # nothing about) is an answer here, not a problem to warn of.
        with threadpool_limits(limits=1), warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            for c in range(3):
                gp = _regressor(len(names)).fit(zs, y[:, c])
                regressors.append(gp)
                squared = (scale[c] * _leave_one_out(gp)) ** 2
                error += float(np.mean(squared))
                shares += squared
        return regressors, error, shares

    def _tune(self) -> None:
        if self.features == "auto":
            z = F.training_data(self.records_)[0]
            self.selected_features_, _ = F.forward_selection(lambda n: self._fit(n)[1:],
                                                             F.varying(z))
        self.regressors_, self.cv_error_, _ = self._fit(self.selected_features_)
        _, self.means_, self.scales_ = _normalise(F.training_data(self.records_)[1])
        self.tuned_at_ = self.n_samples_ = len(self.records_)

    def _refresh(self) -> None:
        z, v = F.training_data(self.records_)
        zs = _inputs(z, self.selected_features_)
        y, self.means_, self.scales_ = _normalise(v)
        from threadpoolctl import threadpool_limits

        with threadpool_limits(limits=1):
            self.regressors_ = [
                _regressor(len(self.selected_features_), gp.kernel_).fit(zs, y[:, c])
                for c, gp in enumerate(self.regressors_)]
        self.n_samples_ = len(self.records_)
