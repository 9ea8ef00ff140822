"""assert_gradient: compare a Jacobian with central differences under step control."""
from __future__ import annotations

import numpy as np


def central_differences(f, x, steps, batched: bool = False):
    """D[s, j, i] = (f(x + h_s e_i) - f(x - h_s e_i)) / 2 h_s for each step h_s (vectors per variable).
    batched: f takes every point at once, (m, n) -> (m, k) (one call, e.g. a batch of the engine)."""
    x = np.asarray(x, float)
    n = len(x)
    H = np.array([np.diag(h) for h in steps])                               # (n_steps, n, n)
    pts = np.concatenate([(x + H).reshape(-1, n), (x - H).reshape(-1, n)])  # + then -, step by step, e_i by e_i
    vals = (np.asarray(f(pts), float) if batched else np.array([np.asarray(f(p), float) for p in pts]))
    plus, minus = vals[:len(pts) // 2], vals[len(pts) // 2:]
    D = (plus - minus).reshape(len(steps), n, -1) / (2 * np.asarray(steps, float))[:, :, None]
    return D.transpose(0, 2, 1)


ROUNDOFF_MM = 1e-14     # an objective's own roundoff, one evaluation to the next (mm)


def roundoff(names):
    """The noise of objectives `names` for assert_gradient: ROUNDOFF_MM in each one's unit (um or mm)."""
    return np.array([ROUNDOFF_MM * (1e3 if n.endswith("_um") else 1.0) for n in names])


def assert_gradient(f, jac, x, rtol=1e-5, scale=None, steps=(1e-4, 1e-5, 1e-6), floor=1e-3, min_checked=0.5,
                    noise=0.0, batched: bool = False):
    """Assert that jac (k, n) is the derivative of f: R^n -> R^k at x.

    Step control: central differences at relative steps `steps` (times `scale`, default max(|x|, 1));
    for each entry the two neighbouring steps that agree best give the reference, and an entry whose
    best pair disagrees by more than rtol is not smooth at this x (an active element switches within
    the step) and is not judged. At least `min_checked` of the entries must be judged. An entry passes
    when |jac - D| <= rtol * max(|D|, floor * max|row of D|) + (the uncertainty of the reference: the
    disagreement of its best pair, plus noise / h, what an absolute error `noise` (scalar, or one per
    row of f) of each value of f makes of a central difference of step h; `roundoff`: a gap is a
    difference of angles times r_c, ~1e-14 mm from one evaluation to the next, and where a derivative
    is itself ~1e-5 um per unit (a touching design's least gap) two steps can agree by chance and still be
    that far off). batched: f takes all the points at once (`central_differences`). Returns (worst
    relative error judged, share of entries judged).
    """
    x = np.asarray(x, float)
    jac = np.atleast_2d(np.asarray(jac, float))
    scale = np.maximum(np.abs(x), 1.0) if scale is None else np.asarray(scale, float)
    D = central_differences(f, x, [s * scale for s in steps], batched)   # (n_steps, k, n)
    h = np.array([s * scale for s in steps])                              # (n_steps, n)
    # each pair's uncertainty: its disagreement and the noise of its smaller step
    noise = np.broadcast_to(np.asarray(noise, float), (D.shape[1],))
    pair_err = np.abs(np.diff(D, axis=0)) + noise[None, :, None] / h[1:, None, :]   # (n_steps - 1, k, n)
    best = np.argmin(pair_err, axis=0)
    ref = np.take_along_axis(D[1:], best[None], axis=0)[0]
    spread = np.take_along_axis(pair_err, best[None], axis=0)[0]
    row = np.max(np.abs(ref), axis=1, keepdims=True)
    denom = np.maximum(np.abs(ref), floor * np.maximum(row, 1e-300))
    smooth = spread <= rtol * denom
    assert smooth.mean() >= min_checked, f"only {smooth.mean():.0%} of the entries are smooth enough to check"
    err = np.maximum(np.abs(jac - ref) - spread, 0.0) / denom
    bad = smooth & (err > rtol)
    assert not bad.any(), (f"derivative mismatch at entries {np.argwhere(bad).tolist()}: analytic "
                           f"{jac[bad].tolist()} vs central differences {ref[bad].tolist()}")
    return (float(err[smooth].max()) if smooth.any() else 0.0), float(smooth.mean())
