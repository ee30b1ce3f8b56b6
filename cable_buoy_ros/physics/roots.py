"""Vectorised root finding in brackets whose end signs are known in advance."""

from __future__ import annotations

import numpy as np

__all__ = ["bracketed_newton"]

COMPACTION_MIN = 32
"""Converged roots that make it worth dropping them from the working arrays: gathering
the arrays costs about as much as evaluating this many roots once more."""


def bracketed_newton(function, lower, upper, lower_sign, xtol=1e-13, maxiter=100,
                     guess=None, args=None):
    """Solve ``function(x) = 0`` in every bracket ``(lower, upper)`` at once.

    Safeguarded Newton: a Newton step that leaves the current bracket is
    replaced by bisection, and every evaluation shrinks the bracket.  The
    sign of ``function`` just inside ``lower`` is *given* (``lower_sign``,
    +1 or -1; just inside ``upper`` it is the opposite) rather than computed,
    so the ends may be poles or roots of a factor; nothing is evaluated
    there.  If there is no sign change inside, the result converges to the
    end where the sign change sits within rounding.

    A root stops moving once its step is within ``xtol``: each root's value
    depends only on its own bracket, guess and parameters, not on which
    other roots are solved with it.

    Parameters
    ----------
    function : callable
        ``function(x, *args) -> (value, derivative)`` for an array ``x``.
        The derivative may be any slope that makes ``x - value / derivative``
        the wanted step (e.g. Halley's).
    lower, upper : ndarray
        Bracket ends, ``lower < upper``, broadcast together.
    lower_sign : ndarray
        Sign of ``function`` just above ``lower``.
    xtol : float
        Tolerance on the last step, relative to the larger bracket end (or 1
        if that is smaller).
    guess : ndarray, optional
        Starting points (default: the midpoints), clipped into the brackets
        to at most the tolerance from an end.
    args : tuple of ndarray, optional
        Per-root parameters of ``function``, broadcast with the brackets.
        When given, converged roots are dropped from later evaluations once
        there are enough of them, and ``function`` then receives the
        remaining roots as a flat array and the matching ``args``; without
        them it is always evaluated on every bracket (it may close over
        arrays shaped like them).

    Returns
    -------
    ndarray
        The roots, shaped like the broadcast brackets.
    """
    arrays = [np.asarray(lower, float), np.asarray(upper, float), np.asarray(lower_sign, float)]
    if guess is not None:
        arrays.append(np.asarray(guess, float))
    parameters = [np.asarray(a) for a in args or ()]
    shapes = {a.shape for a in arrays + parameters}
    shape = shapes.pop() if len(shapes) == 1 else np.broadcast_shapes(*shapes)
    lower, upper, lower_sign = (a.copy() if a.shape == shape else np.broadcast_to(a, shape).copy()
                                for a in arrays[:3])
    tolerance = np.maximum(np.maximum(np.abs(lower), np.abs(upper)), 1.0) * xtol
    if guess is None:
        x = 0.5 * (lower + upper)
    else:
        # Off the ends, which may be roots of a factor, by no more than the tolerance: a
        # guess that says the root is on an end then converges in a step.
        margin = np.minimum(tolerance, (upper - lower) * 0.25)
        x = np.minimum(np.maximum(arrays[3], lower + margin), upper - margin)
    roots = x
    active = None           # flat positions in ``roots`` of the working set, once it shrinks
    done = np.zeros(shape, bool)    # converged members of the working set
    with np.errstate(divide="ignore", invalid="ignore"):
        for _ in range(maxiter):
            value, derivative = function(x, *parameters)
            if args is None and value.shape != x.shape:   # the function broadcasts the brackets
                shape = value.shape
                x, lower, upper, lower_sign, tolerance, done = (
                    np.broadcast_to(a, shape).copy()
                    for a in (x, lower, upper, lower_sign, tolerance, done))
                roots = x
            on_lower_side = np.sign(value) == lower_sign
            np.copyto(lower, x, where=on_lower_side)
            np.copyto(upper, x, where=~on_lower_side)
            stepped = x - value / derivative
            outside = ~((stepped >= lower) & (stepped <= upper))   # True for NaN
            np.copyto(stepped, (lower + upper) * 0.5, where=outside)
            converged = np.abs(stepped - x) <= tolerance
            np.copyto(x, stepped, where=~done)
            done |= converged
            finished = np.count_nonzero(done)
            if finished == done.size:
                break
            if args is not None and finished >= COMPACTION_MIN:
                # The working set becomes flat (parameters too), without the converged roots.
                if active is None:
                    roots = x.reshape(-1)
                    active = np.arange(roots.size)
                    x, lower, upper, lower_sign, tolerance, done = (
                        a.reshape(-1) for a in (x, lower, upper, lower_sign, tolerance, done))
                    parameters = [np.broadcast_to(a, shape).reshape(-1) for a in parameters]
                else:
                    roots[active[done]] = x[done]
                keep = ~done
                active = active[keep]
                x, lower, upper, lower_sign, tolerance = (
                    a[keep] for a in (x, lower, upper, lower_sign, tolerance))
                parameters = [a[keep] for a in parameters]
                done = np.zeros(x.shape, bool)
    if active is not None:
        roots[active] = x
    return roots.reshape(shape)
