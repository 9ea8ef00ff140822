"""Wave generator, deformed neutral curve and the motion of a flexspline tooth (MODEL.md §2, §4).

Angles in radians, lengths in mm. `phi` is a tooth's angle on the undeformed neutral circle, `phi1`
the polar angle of the same point on the deformed neutral curve (both from the major axis, clockwise
from +y). The elementwise formulas take an array namespace `xp` (numpy by default) so that another
backend can evaluate the same expressions.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.optimize import brentq
from scipy.special import ellipe

from .design import Design


class Kinematics(NamedTuple):
    """Pose quantities at phi1, each an array like phi1 (per radian of phi1 for the derivatives)."""

    rho: object      # radius of the neutral curve
    drho: object     # d rho / d phi1
    g: object        # polar angle of the tooth's origin in S2: phi1 - phi2
    beta: object     # rotation of S1 relative to S2: phi1 + mu - phi2
    mu: object       # tilt of the tooth axis beyond the radius
    dg: object       # d g / d phi1
    dbeta: object    # d beta / d phi1


class NeutralCurve:
    """A deformed neutral curve rho(phi1) (inextensible) and the motion it gives; subclasses supply rho.

    The motion parameter of every method is phi1, the polar angle on the deformed curve, except where
    a subclass says otherwise (the small-deformation model moves in phi).
    """

    r_m: float
    ratio: float      # Zf / Zc: phi2 = ratio * phi

    def radius(self, phi1, xp=np):  # pragma: no cover - abstract
        raise NotImplementedError

    def phi_of_phi1(self, phi1, terms=None):
        """phi(phi1) = arc length of the curve from the major axis / r_m, from its Fourier series
        (`phi_terms`): c0 phi1 + sum_k b_k sin(2 k phi1), summed by Clenshaw's recurrence. terms: the
        series of each element (..., K + 1) where the curve's parameters are arrays (a batch's many
        waves); None: the curve's own."""
        phi1 = np.asarray(phi1, dtype=float)
        terms = self.phi_terms if terms is None else terms
        K = terms.shape[-1] - 1
        if K == 0:
            return terms[..., 0] * phi1
        x2 = 2.0 * phi1
        t = 2.0 * np.cos(x2)
        y1, y2 = terms[..., K], None          # y_K = b_K; y_k = b_k + t y_(k+1) - y_(k+2), down to y_1
        for k in range(K - 1, 0, -1):
            y1, y2 = (terms[..., k] + t * y1 if y2 is None else terms[..., k] + t * y1 - y2), y1
        return terms[..., 0] * phi1 + y1 * np.sin(x2)

    @functools.cached_property
    def phi_terms(self) -> np.ndarray:
        """(c0, b_1, ..., b_K) of phi(phi1) = c0 phi1 + sum_k b_k sin(2 k phi1), for a curve whose
        parameters are numbers: the arc-length rate sqrt(rho^2 + rho'^2) / r_m is even and pi-periodic,
        so its cosine series in 2 phi1, from the FFT of samples over a period, integrates term by term.
        The series is exact to rounding for this analytic integrand: the samples double (from 128) until
        the terms beyond K, all below 1e-17, are most of the spectrum."""
        nodes = 128
        while True:
            rho, drho, _ = self.radius(np.arange(nodes) * math.pi / nodes)
            c = np.fft.rfft(np.hypot(rho, drho) / self.r_m).real / nodes
            b = c[1:nodes // 2] / np.arange(1, nodes // 2)          # 2 c_k / (2 k)
            big = np.nonzero(np.abs(b) > 1e-17)[0]
            if big.size == 0 or big[-1] < nodes // 4 or nodes >= 1 << 14:
                return np.r_[c[0], b[:big[-1] + 1] if big.size else []]
            nodes *= 2

    def phi_of_phi1_xp(self, phi1, xp, nodes: int = 32):
        """phi(phi1) by Gauss-Legendre quadrature of the arc length, in any array namespace."""
        x, w = np.polynomial.legendre.leggauss(nodes)
        total = 0.0
        for xi, wi in zip(x, w):
            t = 0.5 * (xi + 1.0) * phi1
            rho, drho, _ = self.radius(t, xp)
            total = total + wi * xp.sqrt(rho * rho + drho * drho)
        return 0.5 * phi1 * total / self.r_m

    def dphi_dphi1(self, phi1, xp=np):
        rho, drho, _ = self.radius(phi1, xp)
        return xp.sqrt(rho * rho + drho * drho) / self.r_m

    def phi1_of_phi(self, phi, tol: float = 1e-15, maxiter: int = 50, terms=None):
        """Inverse of phi_of_phi1 by Newton's method (phi' > 0, so it converges from phi1 = phi)."""
        phi = np.asarray(phi, dtype=float)
        x = phi.copy()
        for _ in range(maxiter):
            step = (self.phi_of_phi1(x, terms) - phi) / self.dphi_dphi1(x)
            x = x - step
            if np.all(np.abs(step) <= tol):
                break
        return x

    def polar(self, phi1):
        """The polar angle phi1 of the tooth's origin at the motion parameter (itself, here)."""
        return np.asarray(phi1, dtype=float)

    def kinematics(self, phi1, xp=np, pose: bool = True, phi_terms=None) -> Kinematics:
        """The pose quantities at phi1; pose=False leaves out g and beta (None), which need phi(phi1), for
        the contact conditions, which depend on the rates only; phi_terms: `phi_of_phi1`'s terms."""
        rho, drho, d2rho = self.radius(phi1, xp)
        mu = xp.arctan(-drho / rho)
        dmu = -(d2rho * rho - drho * drho) / (rho * rho + drho * drho)
        dg = 1.0 - self.ratio * xp.sqrt(rho * rho + drho * drho) / self.r_m
        if not pose:
            return Kinematics(rho, drho, None, None, mu, dg, dg + dmu)
        phi = self.phi_of_phi1(phi1, phi_terms) if xp is np else self.phi_of_phi1_xp(phi1, xp)
        g = phi1 - self.ratio * phi
        return Kinematics(rho, drho, g, g + mu, mu, dg, dg + dmu)

    def axes(self) -> dict:
        """Radii of the curve on the major and the minor axis (summary.json's derived a, b)."""
        return {"a": float(self.radius(0.0)[0]), "b": float(self.radius(math.pi / 2)[0]), "eps": None}

    free: str | None = None     # the constant that makes the curve inextensible (solved for), if any

    def perimeter_excess(self, xp=np, nodes: int = 256):
        """perimeter / (2 pi) - r_m, zero on an inextensible curve: the trapezoid rule, exact to rounding
        for this periodic, analytic integrand; in any namespace (another one: a sum over the nodes, for
        the derivatives of the free constant)."""
        t = np.linspace(0.0, 2.0 * math.pi, nodes + 1)[:-1]
        if xp is np:
            rho, drho, _ = self.radius(t)
            return float(np.mean(np.hypot(rho, drho))) - self.r_m
        total = 0.0
        for tk in t:
            rho, drho, _ = self.radius(float(tk), xp)
            total = total + xp.sqrt(rho * rho + drho * drho)
        return total / nodes - self.r_m


@dataclass(frozen=True)
class EllipticWave(NeutralCurve):
    """Inextensible elliptical neutral curve rho(phi1) = a / sqrt(1 + eps^2 sin^2 phi1), major axis on +y."""

    r_m: float
    a: float
    b: float
    ratio: float
    free = "b"

    @classmethod
    def from_design(cls, d: Design) -> "EllipticWave":
        r_m = d.r_m
        a = r_m + d.deflection
        return cls(r_m=r_m, a=a, b=ellipse_minor_axis(a, r_m), ratio=d.z_f / d.z_c)

    @property
    def eps(self) -> float:
        """Second eccentricity: eps^2 = a^2 / b^2 - 1 (an array where the axes are: one wave an element; a
        symbol where they are)."""
        e2 = self.a ** 2 / self.b ** 2 - 1.0
        if isinstance(e2, float):
            return math.sqrt(e2)
        return np.sqrt(e2) if isinstance(e2, np.ndarray) else e2 ** 0.5

    @functools.cached_property
    def eps2(self):
        """eps^2 as `radius` reads it (eps squared), worked out once a curve."""
        return self.eps ** 2

    def axes(self) -> dict:
        return {"a": self.a, "b": self.b, "eps": self.eps}

    def radius(self, phi1, xp=np):
        """rho, rho', rho'' at phi1."""
        e2 = self.eps2
        s, c = xp.sin(phi1), xp.cos(phi1)
        w = 1.0 + e2 * s * s
        rho = self.a / xp.sqrt(w)
        q = e2 * s * c / w                     # -rho'/rho = tan(mu)
        dq = e2 * ((c * c - s * s) * w - 2.0 * e2 * s * s * c * c) / (w * w)
        drho = -rho * q
        d2rho = rho * q * q - rho * dq
        return rho, drho, d2rho


@dataclass(frozen=True)
class CosineWave(NeutralCurve):
    """Inextensible cosine neutral curve rho(phi1) = r0 + e cos 2 phi1, r0 + e = r_m + w0 (MODEL.md §9)."""

    r_m: float
    r0: float
    e: float
    ratio: float
    free = "e"

    @classmethod
    def from_design(cls, d: Design) -> "CosineWave":
        r_m, w0 = d.r_m, d.deflection

        def excess(e):
            return cls(r_m=r_m, r0=r_m + w0 - e, e=e, ratio=d.z_f / d.z_c).perimeter_excess(nodes=4096)

        # rho > 0 needs e < (r_m + w0) / 2. The perimeter falls from 2 pi (r_m + w0) as e grows, then the
        # ripples lengthen it again: the first e where it equals 2 pi r_m, if there is one, is the curve
        e_max = 0.5 * (r_m + w0) * (1.0 - 1e-9)
        usual = min(3.0 * w0 + 1e-12, e_max)            # where the root lies up to w0 / r_m ~ 0.18
        es = np.array([0.0, usual]) if excess(usual) <= 0.0 else np.linspace(0.0, e_max, 257)
        ex = np.array([excess(v) for v in es])
        down = np.nonzero(ex[1:] <= 0.0)[0]
        if down.size == 0:
            from ..errors import InvalidDesign

            raise InvalidDesign("cosine_not_inextensible",
                                f"no cosine curve r0 + e cos 2 phi1 with r0 + e = r_m + w0 has the perimeter "
                                f"2 pi r_m (w0 / r_m = {w0 / r_m:.3f} is too large for this wave generator)")
        k = int(down[0])
        e = brentq(excess, es[k], es[k + 1], xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)
        return cls(r_m=r_m, r0=r_m + w0 - e, e=e, ratio=d.z_f / d.z_c)

    def radius(self, phi1, xp=np):
        c2, s2 = xp.cos(2.0 * phi1), xp.sin(2.0 * phi1)
        return self.r0 + self.e * c2, -2.0 * self.e * s2, -4.0 * self.e * c2


@dataclass(frozen=True)
class SmallDeformationWave(NeutralCurve):
    """Liu et al. 2025 (eqs. 14, 21, 23): in the undeformed angle phi, rho = r_m + w0 cos 2 phi,
    mu = (2 w0 / r_m) sin 2 phi, phi1 = phi - w0 sin 2 phi / (2 r_m). The motion parameter is phi."""

    r_m: float
    w0: float
    ratio: float

    @classmethod
    def from_design(cls, d: Design) -> "SmallDeformationWave":
        return cls(r_m=d.r_m, w0=d.deflection, ratio=d.z_f / d.z_c)

    def radius(self, phi, xp=np):
        c2, s2 = xp.cos(2.0 * phi), xp.sin(2.0 * phi)
        return self.r_m + self.w0 * c2, -2.0 * self.w0 * s2, -4.0 * self.w0 * c2

    def phi_of_phi1(self, phi1, terms=None):
        return np.asarray(phi1, dtype=float)

    @property
    def phi_terms(self) -> np.ndarray:
        return np.ones(1)           # phi = phi1: the motion parameter is phi

    def phi_of_phi1_xp(self, phi1, xp, nodes: int = 32):
        return phi1

    def dphi_dphi1(self, phi1, xp=np):
        return 1.0 + 0.0 * phi1

    def phi1_of_phi(self, phi, tol: float = 1e-15, maxiter: int = 50, terms=None):
        return np.asarray(phi, dtype=float)

    def polar(self, phi):
        phi = np.asarray(phi, dtype=float)
        return phi - self.w0 * np.sin(2.0 * phi) / (2.0 * self.r_m)

    def kinematics(self, phi, xp=np, pose: bool = True, phi_terms=None) -> Kinematics:
        rho, drho, _ = self.radius(phi, xp)
        k = 2.0 * self.w0 / self.r_m
        mu, dmu = k * xp.sin(2.0 * phi), 2.0 * k * xp.cos(2.0 * phi)
        phi1 = phi - self.w0 * xp.sin(2.0 * phi) / (2.0 * self.r_m)
        dphi1 = 1.0 - self.w0 * xp.cos(2.0 * phi) / self.r_m
        g, dg = phi1 - self.ratio * phi, dphi1 - self.ratio
        return Kinematics(rho, drho, g, g + mu, mu, dg, dg + dmu)


def build_wave(d: Design) -> NeutralCurve:
    """The neutral curve the design asks for (MODEL.md §2 and §9)."""
    if d.wave_generator == "cosine":
        return SmallDeformationWave.from_design(d) if d.kinematics == "small_deformation" else CosineWave.from_design(d)
    return EllipticWave.from_design(d)


def wave_formulas(d, free, xp=np) -> NeutralCurve:
    """The neutral curve of d (whose lengths may be symbols of the namespace xp) with its free constant
    (`NeutralCurve.free`: the ellipse's b, the cosine's e; unused by the small-deformation curve) given:
    `build_wave` with the constant that it solves for as an input (`derivatives.symbolic`)."""
    ratio = d.z_f / d.z_c
    if d.wave_generator == "cosine":
        if d.kinematics == "small_deformation":
            return SmallDeformationWave(r_m=d.r_m, w0=d.deflection, ratio=ratio)
        return CosineWave(r_m=d.r_m, r0=d.r_m + d.deflection - free, e=free, ratio=ratio)
    return EllipticWave(r_m=d.r_m, a=d.r_m + d.deflection, b=free, ratio=ratio)


def ellipse_minor_axis(a: float, r_m: float) -> float:
    """b such that the ellipse (a, b) has the perimeter 2 pi r_m: 4 a E(1 - b^2/a^2) = 2 pi r_m."""
    if not 0.0 < r_m < a:
        raise ValueError(f"need 0 < r_m < a, got r_m={r_m}, a={a}")
    return brentq(lambda b: 4.0 * a * ellipe(1.0 - (b / a) ** 2) - 2.0 * math.pi * r_m,
                  1e-9 * a, a, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)


def to_s2(kin: Kinematics, x1, y1, xp=np):
    """r2 = M21(phi1) r1: the S1 point (x1, y1) in S2 (MODEL.md §4)."""
    cb, sb = xp.cos(kin.beta), xp.sin(kin.beta)
    return (cb * x1 + sb * y1 + kin.rho * xp.sin(kin.g),
            -sb * x1 + cb * y1 + kin.rho * xp.cos(kin.g))


def velocity_s1(kin: Kinematics, xp=np):
    """Translational part of W21^T dM21/dphi1, in S1: (rho g' cos mu - rho' sin mu, rho' cos mu + rho g' sin mu).

    The full relative velocity of the S1 point (x, y) per radian of phi1 is beta' (y, -x) + V.
    """
    cm, sm = xp.cos(kin.mu), xp.sin(kin.mu)
    return (kin.rho * kin.dg * cm - kin.drho * sm, kin.drho * cm + kin.rho * kin.dg * sm)
