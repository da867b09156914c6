"""Vectorised real roots of low-degree polynomials and the exact extrema of a polynomial on [0, 1].

The 3-5-3 feasibility check needs, for thousands of segments at once, the largest |p'(s)| and
|p''(s)| on s ∈ [0, 1]: the extrema lie at the interval ends or at real roots of the next
derivative (a cubic at most), so closed-form roots (Cardano / trigonometric, with a Newton polish)
give them exactly. Coefficients are in ascending order along the last axis: c[..., k] · s**k.
"""

from __future__ import annotations

import numpy as np

_EPS = 1e-12


def horner(coeffs: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Evaluate sum_k coeffs[..., k] s**k; ``s`` is (..., m) (m points per polynomial) -> (..., m)."""
    n = coeffs.shape[-1]
    if n == 1:
        return np.zeros(np.broadcast_shapes(coeffs.shape[:-1] + (1,), np.shape(s))) + coeffs
    out = coeffs[..., n - 1 : n] * s + coeffs[..., n - 2 : n - 1]
    for k in range(n - 3, -1, -1):
        out *= s
        out += coeffs[..., k : k + 1]
    return out


def derivative(coeffs: np.ndarray) -> np.ndarray:
    """Coefficients of d/ds, one degree less."""
    k = np.arange(1, coeffs.shape[-1])
    return coeffs[..., 1:] * k


def quadratic_roots(c2, c1, c0) -> np.ndarray:
    """Real roots of c2 s² + c1 s + c0 -> (..., 2), NaN where absent.

    The cancellation-free form r1 = q / c2, r2 = c0 / q with q = -(c1 + sign(c1) sqrt(disc)) / 2 also
    covers c2 -> 0: r1 runs off to infinity and r2 tends to the linear root -c0 / c1.
    """
    disc = c1 * c1 - 4.0 * c2 * c0
    sq = np.sqrt(np.maximum(disc, 0.0))
    q = -0.5 * (c1 + np.copysign(sq, c1))
    real = disc >= 0
    roots = np.empty(np.shape(c0) + (2,))
    roots[..., 0] = np.where(real & (c2 != 0), q / np.where(c2 == 0, 1.0, c2), np.nan)
    roots[..., 1] = np.where(real & (q != 0), c0 / np.where(q == 0, 1.0, q), np.nan)
    return roots


def _newton(coeffs4: tuple, roots: np.ndarray, steps: int) -> np.ndarray:
    a, b, c, d = (x[..., None] for x in coeffs4)
    for _ in range(steps):
        f = ((a * roots + b) * roots + c) * roots + d
        df = (3.0 * a * roots + 2.0 * b) * roots + c
        step = f / np.where(df == 0, np.inf, df)
        roots = roots - np.where(np.isfinite(step), step, 0.0)
    return roots


def cubic_roots(c3, c2, c1, c0, near_quadratic: float = 1e-3) -> np.ndarray:
    """Real roots of c3 s³ + c2 s² + c1 s + c0 -> (..., 3), NaN where absent.

    Cardano (cancellation-free form) for one real root, the trigonometric form for three. Where |c3| < near_quadratic · sum|c| the closed form
    loses the finite roots to cancellation, so the quadratic's roots seed three Newton steps instead
    and the third entry holds the quadratic's vertex: two nearby cubic roots born from a near-double
    quadratic root lie next to it. (So the third entry is then a critical-point candidate, which is
    all the extremum search needs.) Where c3 is exactly 0 everywhere (the derivative of a cubic, or
    a padded lower degree) the quadratic's roots are the roots and the closed form is skipped.
    """
    c3, c2, c1, c0 = (np.asarray(x, dtype=float) for x in (c3, c2, c1, c0))
    if not np.any(c3):
        return _quadratic_seed(c2, c1, c0, np.empty(np.shape(c0) + (3,)))
    scale = np.abs(c3) + np.abs(c2) + np.abs(c1) + np.abs(c0) + 1e-300
    is_cubic = np.abs(c3) >= near_quadratic * scale
    a = np.where(is_cubic, c3, 1.0)
    inv = 1.0 / a
    A, B, C = c2 * inv, c1 * inv, c0 * inv
    A3 = A * (1.0 / 3.0)
    p3 = (B - A * A3) * (1.0 / 3.0)  # p / 3 of the depressed cubic y³ + p y + q
    hq = 0.5 * ((2.0 / 27.0) * A * A * A - A3 * B + C)  # q / 2
    disc = hq * hq + p3 * p3 * p3
    sq = np.sqrt(np.maximum(disc, 0.0))
    u = -np.copysign(np.cbrt(np.abs(hq) + sq), hq)
    one = np.where(u == 0, 0.0, u - p3 / np.where(u == 0, 1.0, u))
    P3 = np.maximum(-p3, 1e-100)
    m = 2.0 * np.sqrt(P3)
    theta = np.arccos(np.minimum(np.maximum(-hq / (P3 * np.sqrt(P3)), -1.0), 1.0)) * (1.0 / 3.0)
    three = disc <= 0
    roots = np.empty(c0.shape + (3,))
    roots[..., 0] = np.where(three, m * np.cos(theta), one) - A3
    roots[..., 1] = np.where(three, m * np.cos(theta - 2.0 * np.pi / 3.0), np.nan) - A3
    roots[..., 2] = np.where(three, m * np.cos(theta + 2.0 * np.pi / 3.0), np.nan) - A3
    if not np.all(is_cubic):
        seed = _quadratic_seed(c2, c1, c0, np.empty_like(roots))
        if np.any((c3 != 0) & ~is_cubic):  # a small but non-zero c3: polish the quadratic's roots
            seed[..., :2] = _newton((c3, c2, c1, c0), seed[..., :2], 3)
        roots = np.where(is_cubic[..., None], roots, seed)
    return roots


def _quadratic_seed(c2, c1, c0, out: np.ndarray) -> np.ndarray:
    """(..., 3): the quadratic's two roots and its vertex (see ``cubic_roots``)."""
    out[..., :2] = quadratic_roots(c2, c1, c0)
    out[..., 2] = -c1 / (2.0 * np.where(c2 == 0, np.inf, c2))
    return out


def _candidates(roots: np.ndarray) -> np.ndarray:
    """Interval ends plus the roots inside [0, 1] (others moved to s = 0, which is a candidate anyway)."""
    inside = np.where((roots >= 0) & (roots <= 1), roots, 0.0)
    ends = np.broadcast_to(np.array([0.0, 1.0]), roots.shape[:-1] + (2,))
    return np.concatenate([ends, inside], axis=-1)


def max_abs_on_unit(coeffs: np.ndarray) -> np.ndarray:
    """Exact max_{s in [0,1]} |p(s)| for p of degree <= 4 (coeffs (..., <=5)) -> (...)."""
    c = np.zeros(coeffs.shape[:-1] + (5,))
    c[..., : coeffs.shape[-1]] = coeffs
    d = derivative(c)  # (..., 4): cubic
    s = _candidates(cubic_roots(d[..., 3], d[..., 2], d[..., 1], d[..., 0]))
    return np.abs(horner(c, s)).max(axis=-1)


def range_on_unit(coeffs: np.ndarray, max_steps: int = 100) -> tuple[np.ndarray, np.ndarray]:
    """Exact (min, max) of p(s) on [0, 1] for p of degree <= 5 (coeffs (..., <=6)).

    The extrema are at the ends or at roots of p' (a quartic). p' is monotonic between consecutive
    roots of p'' (a cubic), so each such bracket holds at most one root, found by Newton's method
    safeguarded by bisection (a step that leaves the shrinking bracket is replaced by its midpoint).
    It stops when, for every bracket, how far p can still move is below 1e-15 of the polynomial's
    scale: width · max|p'| at the bracket ends (a bound, p' being monotonic there) or, once Newton
    converges from one side, p'(x)² / |p''(x)| (the quadratic model's change of p to the root).
    """
    c = np.zeros(coeffs.shape[:-1] + (6,))
    c[..., : coeffs.shape[-1]] = coeffs
    d = derivative(c)  # (..., 5)
    e = derivative(d)  # (..., 4)
    knots = np.sort(_candidates(cubic_roots(e[..., 3], e[..., 2], e[..., 1], e[..., 0])), axis=-1)  # (..., 5)
    lo, hi = knots[..., :-1], knots[..., 1:]  # (..., 4) brackets
    f_lo, f_hi = horner(d, lo), horner(d, hi)
    has_root = (f_lo * f_hi) <= 0
    lo = np.where(has_root & (f_hi != 0), lo, hi)  # no root, or a root at hi: a zero-width bracket
    hi = np.where(f_lo == 0, lo, hi)  # a root at lo (e.g. a cubic's double root at s = 0)
    f_hi = np.where(f_lo == 0, f_lo, f_hi)
    tol = 1e-15 * (np.abs(c).sum(axis=-1, keepdims=True) + 1e-300)
    x = 0.5 * (lo + hi)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for _ in range(max_steps):
            fx, dfx = horner(d, x), horner(e, x)
            step = fx / dfx
            bracket = (hi - lo) * np.maximum(np.abs(f_lo), np.abs(f_hi))
            if np.all((bracket <= tol) | (np.abs(step * fx) <= tol)):
                x = np.where((x - step >= lo) & (x - step <= hi), x - step, x)
                break
            left = (f_lo * fx) <= 0  # the root is in [lo, x]
            hi, f_hi = np.where(left, x, hi), np.where(left, fx, f_hi)
            lo, f_lo = np.where(left, lo, x), np.where(left, f_lo, fx)
            newton = x - step
            x = np.where((newton >= lo) & (newton <= hi), newton, 0.5 * (lo + hi))
    roots = np.where(has_root, x, 0.0)
    values = horner(c, np.concatenate([knots[..., [0, -1]], roots], axis=-1))
    return values.min(axis=-1), values.max(axis=-1)


def unit_cubic_candidates(
    c3, c2, c1, c0, near_quadratic: float = 1e-4, scaled: bool = False, out: np.ndarray | None = None
) -> np.ndarray:
    """Points of [0, 1] that include every real root of c3 s³ + c2 s² + c1 s + c0 inside it -> (4, ...).

    The lean form of ``cubic_roots`` for the optimisers' hot path: both closed forms (Cardano's one
    real root and the three trigonometric ones) are computed for every element without selecting,
    and each is clipped into [0, 1] (NaN -> 0). The entries that are not roots are still points of
    [0, 1], so a maximum over them can only miss nothing: a superset of the critical points is all
    the extremum search needs. Where |c3| <= near_quadratic · sum|c| the closed form would lose
    precision to cancellation, so those elements take ``cubic_roots`` (quadratic seeds + Newton).
    ``scaled``: the arguments are (c3, c2 / 3, c1 / 3, c0 / 2), which saves three multiplies.
    """
    if scaled:
        a, b3, c3_, d2 = c3, c2, c1, c0
    else:
        a, b3, c3_, d2 = c3, c2 * (1.0 / 3.0), c1 * (1.0 / 3.0), c0 * 0.5
    if out is None:
        out = np.empty((4,) + np.shape(c0))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        unit_cubic_closed_form(a, b3, c3_, d2, out)
    flat = np.abs(a) <= near_quadratic * (np.abs(b3) * 3.0 + np.abs(c3_) * 3.0 + np.abs(d2) * 2.0)
    if flat.any():
        replace_nearly_quadratic(flat, a, b3, c3_, d2, out)
    return out


def unit_cubic_closed_form(a, b3, c3_, d2, out: np.ndarray) -> np.ndarray:
    """The closed-form part of ``unit_cubic_candidates`` for (c3, c2 / 3, c1 / 3, c0 / 2), into out (4, ...).

    Raises no floating-point warnings only inside ``np.errstate(divide=, invalid=, over="ignore")``.
    """
    inv = 1.0 / a
    A3 = b3 * inv  # c2 / 3 c3
    B3 = c3_ * inv  # c1 / 3 c3
    A3sq = A3 * A3
    p3 = B3 - A3sq  # p / 3 of the depressed cubic y³ + p y + q
    hq = A3 * (A3sq - 1.5 * B3) + d2 * inv  # q / 2
    disc = hq * hq + p3 * p3 * p3
    u = np.cbrt(np.abs(hq) + np.sqrt(disc))  # NaN where three real roots: handled by the clip
    np.copysign(u, -hq, out=u)
    np.subtract(u - p3 / u, A3, out=out[0])
    P3 = -p3
    sq = np.sqrt(P3)
    cos3 = np.fmin(np.fmax(-hq / (P3 * sq), -1.0), 1.0)
    theta = np.arccos(cos3) * (1.0 / 3.0)
    mc, ms = (2.0 * sq) * np.cos(theta), (np.sqrt(3.0) * sq) * np.sin(theta)
    np.subtract(mc, A3, out=out[1])
    mc *= -0.5
    mc -= A3
    np.add(mc, ms, out=out[2])  # m cos(θ − 2π/3)
    np.subtract(mc, ms, out=out[3])  # m cos(θ + 2π/3)
    np.fmax(out, 0.0, out=out)
    np.fmin(out, 1.0, out=out)
    return out


def replace_nearly_quadratic(flat, a, b3, c3_, d2, out: np.ndarray) -> None:
    """Overwrite the candidates of the ``flat`` (nearly quadratic) elements with ``cubic_roots``'."""
    with np.errstate(all="ignore"):
        seed = cubic_roots(a[flat], 3.0 * b3[flat], 3.0 * c3_[flat], 2.0 * d2[flat], near_quadratic=np.inf)
    out[:3, flat] = np.fmin(np.fmax(np.moveaxis(seed, -1, 0), 0.0), 1.0)
    out[3, flat] = 0.0
