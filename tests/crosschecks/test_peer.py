"""Against a published peer: Liu et al. 2025's double-arc profile and their method's contacts (MODEL.md §9)."""
import math

import numpy as np
import pytest
from conftest import REPO

import hdopt
from hdopt.engine.analysis import analyse


@pytest.fixture(scope="module")
def liu():
    cfg = hdopt.load_config(REPO / "configs" / "liu2025.yaml")
    return cfg, analyse(cfg.design(), cfg.numerics())


def test_liu_profile_values(liu):
    # MODEL.md §9 prints 7 significant digits
    cfg, a = liu
    t = a.tooth
    assert a.design.r_m == pytest.approx(24.275, abs=1e-9)
    assert t.gamma == pytest.approx(0.2870367, abs=1e-6)
    assert (t.l1, t.l2, t.l3) == pytest.approx((0.2682503, 0.4008491, 0.7293356), abs=1e-6)
    ds = 0.35
    assert t.A[1] == pytest.approx(ds + 0.375 + 0.275, abs=1e-12)       # on the tip line
    assert t.D[1] == pytest.approx(ds, abs=1e-12)                       # on the root line


def test_liu_contacts_agree_with_the_papers_method(liu):
    """Envelope condition dx/dl dy/dphi - dy/dl dx/dphi = 0 by finite differences on a pose x arc-length
    grid with the small-deformation motion, roots by sign change: within 1 µm of hdopt's contacts."""
    cfg, a = liu
    d, t = a.design, a.tooth
    r_m, w0, ratio = d.r_m, d.w0, d.z_f / d.z_c
    phi = np.linspace(-math.pi / 2, math.pi / 2, 36001)[:, None]
    c = a.contacts
    u = np.unique(c.u)[::10]
    h = 1e-6

    def r2(l, ph):
        x1, y1 = t.point(l)
        phi1 = ph - w0 * np.sin(2 * ph) / (2 * r_m)
        rho = r_m + w0 * np.cos(2 * ph)
        mu = 2 * w0 / r_m * np.sin(2 * ph)
        g, beta = phi1 - ratio * ph, phi1 + mu - ratio * ph
        return (np.cos(beta) * x1 + np.sin(beta) * y1 + rho * np.sin(g),
                -np.sin(beta) * x1 + np.cos(beta) * y1 + rho * np.cos(g))

    X, Y = r2(u[None, :], phi)
    Xp, Yp = r2(np.minimum(u + h, t.l3)[None, :], phi)
    Xm, Ym = r2(np.maximum(u - h, 0.0)[None, :], phi)
    dl = np.minimum(u + h, t.l3) - np.maximum(u - h, 0.0)
    xl, yl = (Xp - Xm) / dl, (Yp - Ym) / dl
    xf, yf = np.gradient(X, phi[:, 0], axis=0), np.gradient(Y, phi[:, 0], axis=0)
    E = xl * yf - yl * xf
    i, j = np.nonzero(np.sign(E[:-1]) * np.sign(E[1:]) < 0)
    w = E[i, j] / (E[i, j] - E[i + 1, j])
    px, py = X[i, j] + w * (X[i + 1, j] - X[i, j]), Y[i, j] + w * (Y[i + 1, j] - Y[i, j])
    R = np.hypot(px, py)
    lo, hi = d.band
    keep = (R >= lo) & (R <= hi)
    liu_u, liu_xy = u[j[keep]], np.c_[px[keep], py[keep]]
    sel = np.isin(c.u, u) & (np.min(np.abs(np.hypot(c.x2, c.y2)[:, None] - np.array(d.band)), axis=1) > 1e-6)
    dist = [np.hypot(*(liu_xy[liu_u == uu] - (x, y)).T).min() for uu, x, y in zip(c.u[sel], c.x2[sel], c.y2[sel])
            if np.any(liu_u == uu)]
    assert len(dist) >= 0.97 * sel.sum()
    assert max(dist) < 1e-3
