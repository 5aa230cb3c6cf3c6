"""The exceptions a caller of ntsmc may catch, apart from the ValueError of a bad argument."""

from __future__ import annotations

__all__ = ["NotPositiveDefinite"]


class NotPositiveDefinite(ValueError):
    """A matrix that a solve M x = b needs is refused by the rule of ntsmc.linalg: an entry not finite, M not
    symmetric within its tolerance, or a Cholesky pivot not above its tolerance (singular or indefinite). The
    message is the C core's for the same matrix (ntsmc_linalg.h).

    M of a chain with positive masses and lengths is positive definite at every finite state, so within a closed
    loop this is the state having stopped being finite: `ntsmc.simulate.simulate` reports it as Diverged, as the
    C core's solve makes the native loop do. A nominal model M₀ fed from outside (a plant's outputs, the laws'
    ExternalModel) is refused with it as the controller FMUs refuse it."""
