"""The generalized likelihood ratios of the FDD (estimation/fdd.py, docs/fdd.md): a candidate
loss's sums (A, B, C) and its roll/pitch channel's (E, F) in, log-likelihood ratios and loss
estimates out, with the model's relative error delta profiled out (bounded to FDD_MDL_LO ..
FDD_MDL_HI from round 4). Pure numba functions, no state."""
import math

from numba import njit


@njit(cache=True, inline="always")
def ll_prof(lam, a, b, c, ep, f, dlim):
    """The log-likelihood of a loss lam (the model's units, before the gain) with the model's
    relative error delta profiled out over dlim[0] <= delta <= dlim[1]: max over delta of
    lam A + delta F - lam^2 B / 2 - delta^2 ep / 2 - lam delta C (ep = E + p0), up to a term
    common to the slot."""
    d = min(max((f - lam * c) / ep, dlim[0]), dlim[1])
    return lam * a + d * f - 0.5 * lam * lam * b - 0.5 * d * d * ep - lam * d * c


@njit(cache=True, inline="always")
def lam_prof(lam_u, a, b, c, ep, f, dlim):
    """The loss (the model's units) of largest ll_prof: the unbounded profile's lam_u = A' / B'
    while its delta is within dlim, else the one at the bound its delta passes, (A - bound C) / B
    (the profile is concave and smooth: its maximum is the one of these that lies in its own
    range, the best of the three)."""
    d_u = (f - lam_u * c) / ep
    if dlim[0] <= d_u <= dlim[1]:
        return lam_u
    best = lam_u
    ll_best = ll_prof(lam_u, a, b, c, ep, f, dlim)
    for k in range(2):
        lam_k = (a - dlim[k] * c) / b
        ll_k = ll_prof(lam_k, a, b, c, ep, f, dlim)
        if ll_k > ll_best:
            best = lam_k
            ll_best = ll_k
    return best


@njit(cache=True, inline="always")
def llr(a, b, c, e, f, p0, gain, lam0, lam1, ll_alt, dlim):
    """Log-likelihood ratio of a loss lam1 against lam0 for the sums (A, B, C) of a candidate
    and (E, F) of its roll/pitch channel, with the model's relative error delta (prior
    precision p0) profiled out: A' = A - C F / (E + p0), B' = B - C^2 / (E + p0);
    lam~ = gain A' / B', precision P = B' / gain^2, LL(lam) = P (lam lam~ - lam^2 / 2),
    L = LL(lam1) - max(LL(lam0), ll_alt) (ll_alt: an alternative null on the same channels, the
    opposite rotor's regain of regain_ll; -inf none: L = P (lam1 - lam0) (lam~ - (lam0 +
    lam1) / 2)). Returns (L, lam~, T0), T0 = A'^2 / B' the statistic of any loss (or gain)
    against none.

    dlim = (lo, hi) not (-inf, inf) (FDD_MDL_LO, FDD_MDL_HI): delta is profiled over [lo, hi]
    only (the vehicle answers 1 + lo to 1 + hi times the model's roll/pitch acceleration),
    LL(lam) = ll_prof(lam / gain) - ll_prof(0) and T0 = 2 max LL: an unbounded delta fits the
    axis' response to a loss of either opposite rotor (delta -6 or +10 in the first ticks after a
    loss while the law reacts) and leaves the yaw and vertical channels, which do not tell
    opposite rotors apart, to decide (docs/fdd.md, round 4)."""
    ap = a - c * f / (e + p0)
    bp = b - c * c / (e + p0)
    if bp <= 0.0:
        return -math.inf, 0.0, 0.0
    if dlim[0] > -math.inf or dlim[1] < math.inf:
        ep = e + p0
        ll0 = ll_prof(0.0, a, b, c, ep, f, dlim)
        lam_r = lam_prof(ap / bp, a, b, c, ep, f, dlim)
        lam = gain * lam_r
        t0 = 2.0 * (ll_prof(lam_r, a, b, c, ep, f, dlim) - ll0)
        ll1 = ll_prof(lam1 / gain, a, b, c, ep, f, dlim) - ll0
        llz = ll_prof(lam0 / gain, a, b, c, ep, f, dlim) - ll0
        return ll1 - max(llz, ll_alt), lam, t0
    lam = gain * (ap / bp)
    prec = bp / (gain * gain)
    llr = prec * (lam1 - lam0) * (lam - 0.5 * (lam0 + lam1))
    if ll_alt > -math.inf:
        llr -= max(0.0, ll_alt - prec * (lam0 * lam - 0.5 * lam0 * lam0))
    return llr, lam, ap * ap / bp


@njit(cache=True, inline="always")
def regain_ll(a, b, c, e, f, p0, gain, lam_min, dlim):
    """Log-likelihood against no change of a candidate's best regain lam in [lam_min, 0] (lam~,
    negative: more thrust than the model holds): LL(lam) = P (lam lam~ - lam^2 / 2) as llr, at
    lam~ clamped (dlim bounded: the bounded profile of llr, concave, at its maximizer clamped);
    -inf (no such hypothesis) for lam_min >= 0. Opposite rotors share their channels (axis,
    yaw, vertical): their log-likelihoods of one onset compare directly."""
    if lam_min >= 0.0:
        return -math.inf
    ap = a - c * f / (e + p0)
    bp = b - c * c / (e + p0)
    if bp <= 0.0:
        return 0.0
    if dlim[0] > -math.inf or dlim[1] < math.inf:
        ep = e + p0
        lam_r = min(max(lam_prof(ap / bp, a, b, c, ep, f, dlim), lam_min / gain), 0.0)
        return ll_prof(lam_r, a, b, c, ep, f, dlim) - ll_prof(0.0, a, b, c, ep, f, dlim)
    prec = bp / (gain * gain)
    lam_hat = gain * ap / bp
    lam = min(max(lam_hat, lam_min), 0.0)
    return prec * (lam * lam_hat - 0.5 * lam * lam)


@njit(cache=True, inline="always")
def beyond(lam, t0, lam_max, h):
    """Whether a loss estimate lam (statistic against none t0 = P lam^2) is beyond a total
    loss for sure: the log-likelihood ratio of lam_max against a total loss reaches h
    (P (lam_max - 1) (lam - (1 + lam_max) / 2) >= h). No rotor loses more than all its thrust:
    that reads a regain (of the opposite rotor), or a model gone wrong, not a loss."""
    if lam <= lam_max:
        return False
    return t0 / (lam * lam) * (lam_max - 1.0) * (lam - 0.5 * (1.0 + lam_max)) >= h
