"""Vectorised root finding in brackets whose end signs are known in advance."""

from __future__ import annotations

import numpy as np

__all__ = ["bracketed_newton"]


def bracketed_newton(function, lower, upper, lower_sign, xtol=1e-13, maxiter=100,
                     guess=None):
    """Solve ``function(x) = 0`` in every bracket ``(lower, upper)`` at once.

    Safeguarded Newton: a Newton step that leaves the current bracket is
    replaced by bisection, and every evaluation shrinks the bracket.  The
    sign of ``function`` just inside ``lower`` is *given* (``lower_sign``,
    +1 or -1; just inside ``upper`` it is the opposite) rather than computed,
    so the ends may be poles or roots of a factor; nothing is evaluated
    there.  If there is no sign change inside, the result converges to the
    end where the sign change sits within rounding.

    Parameters
    ----------
    function : callable
        ``function(x) -> (value, derivative)`` for an array ``x``.
    lower, upper : ndarray
        Bracket ends, ``lower < upper``, broadcast together.
    lower_sign : ndarray
        Sign of ``function`` just above ``lower``.
    xtol : float
        Relative tolerance on the root.
    guess : ndarray, optional
        Starting points (default: the midpoints), clipped into the brackets.

    Returns
    -------
    ndarray
        The roots, shaped like the broadcast brackets.
    """
    arrays = [np.asarray(lower, float), np.asarray(upper, float), np.asarray(lower_sign, float)]
    if guess is not None:
        arrays.append(np.asarray(guess, float))
    arrays = [array.copy() for array in np.broadcast_arrays(*arrays)]
    lower, upper, lower_sign = arrays[:3]
    if guess is None:
        x = 0.5 * (lower + upper)
    else:
        margin = 1e-9 * (upper - lower)
        x = np.clip(arrays[3], lower + margin, upper - margin)
    with np.errstate(divide="ignore", invalid="ignore"):
        for _ in range(maxiter):
            value, derivative = function(x)
            if value.shape != x.shape:  # parameters of the function broadcast the brackets
                x, lower, upper, lower_sign = (np.broadcast_to(array, value.shape).copy()
                                               for array in (x, lower, upper, lower_sign))
            on_lower_side = np.sign(value) == lower_sign
            lower = np.where(on_lower_side, x, lower)
            upper = np.where(on_lower_side, upper, x)
            newton = x - value / derivative
            newton[value == 0.0] = x[value == 0.0]
            inside = (newton >= lower) & (newton <= upper)   # False for NaN
            new_x = np.where(inside, newton, 0.5 * (lower + upper))
            converged = np.abs(new_x - x) <= xtol * np.maximum(np.abs(new_x), 1.0)
            x = new_x
            if converged.all():
                break
    return x
