"""The inputs of the meshing model in the units of the core: millimetres and radians (MODEL.md §1).

The configuration (hdopt.config) is the only place where degrees and coefficients of the user's YAML
become these numbers; the core never sees a degree.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace


@dataclass(frozen=True)
class Design:
    """One harmonic drive: gear set, flexspline tooth and circular spline band. Lengths in mm."""

    m: float                 # module
    z_f: int                 # flexspline teeth
    z_c: int                 # circular spline teeth
    w0: float                # radial deformation on the major axis, mm
    ha: float                # FS addendum coefficient ha*
    hf: float                # FS dedendum coefficient hf*
    ks: float                # FS arc tooth thickness on the pitch circle / (pi m)
    tb: float                # common tangent above the pitch point, modules
    tc: float                # common tangent below the pitch point, modules
    rim: float               # rim thickness under the root delta*, modules
    ha_c: float              # CS addendum coefficient
    hf_c: float              # CS dedendum coefficient
    rho_a: float             # convex (tip) arc radius, mm
    rho_f: float             # concave (root) arc radius, mm
    gamma: float             # common tangent inclination to the tooth axis, rad
    wave_generator: str = "ellipse"     # ellipse | cosine (MODEL.md §9)
    kinematics: str = "exact"           # exact | small_deformation (cosine only)
    centres: tuple[float, ...] | None = None   # Liu's construction: r1, c1, e1, r2, c2, e2, ha, hf, mu_s, mu_t
    fs_offset: float = 0.0   # mm, normal offset of the FS flank (+: material added, MODEL.md §10)
    cs_offset: float = 0.0   # mm, normal offset of the double-arc CS flanks (+: material removed)
    given_cs: tuple[float, ...] | None = None   # a CS that exists: K1x, K1y, R1 (concave), K2x, K2y, R2 (convex), S2
    w0_scale: float = 1.0    # a face section's deflection over the design section's: (L + z) / L (MODEL.md §12)
    fs_shift: float = 0.0    # mm, rigid shift of the whole FS tooth along -y1, toward the gear centre (MODEL.md §12)
    taper: float = 0.0       # mm per mm, the face's taper kappa (1e-3 face.taper_um_per_mm): a section at z has
                             # fs_shift = taper z (`model.face`); the tooth itself reads fs_shift only

    @property
    def deflection(self) -> float:
        """The radial deformation on the major axis the wave generator gives this section, mm: w0 at the
        design section, w0 (L + z) / L at a section z of a coned cup (MODEL.md §12)."""
        return self.w0 * self.w0_scale

    @property
    def r_f(self) -> float:
        """FS pitch radius."""
        return self.m * self.z_f / 2.0

    @property
    def r_c(self) -> float:
        """CS pitch radius."""
        return self.m * self.z_c / 2.0

    @property
    def r_tip(self) -> float:
        return self.r_f + self.ha * self.m

    @property
    def r_root(self) -> float:
        return self.r_f - self.hf * self.m

    @property
    def r_m(self) -> float:
        """Radius of the undeformed neutral circle (Liu's construction: r_f - ds - hf)."""
        if self.centres is not None:
            return self.r_f - self.liu_ds - self.centres[7]
        return self.r_root + self.rim * self.m / 2.0

    @property
    def liu_ds(self) -> float:
        """Liu's ds = s - t/2 with s = mu_s m Zf, t = mu_t s (the root line's height over the neutral curve)."""
        s = self.centres[8] * self.m * self.z_f
        return s - self.centres[9] * s / 2.0

    @property
    def band(self) -> tuple[float, float]:
        """Radial band of the CS flank in S2: (CS tip circle, CS root circle)."""
        return self.r_c - self.ha_c * self.m, self.r_c + self.hf_c * self.m

    def scaled(self, k: float) -> "Design":
        """The same design with every length multiplied by k (angles and coefficients unchanged)."""
        return replace(self, m=self.m * k, w0=self.w0 * k, rho_a=self.rho_a * k, rho_f=self.rho_f * k,
                       fs_offset=self.fs_offset * k, cs_offset=self.cs_offset * k, fs_shift=self.fs_shift * k,
                       given_cs=None if self.given_cs is None else tuple(v * k for v in self.given_cs),
                       centres=None if self.centres is None else tuple(
                           v * k if i < 8 else v for i, v in enumerate(self.centres)))


def seed_base() -> Design:
    """The seed paper's base design (MODEL.md §1 defaults)."""
    m, z_f, z_c = 0.32, 160, 162
    return Design(m=m, z_f=z_f, z_c=z_c, w0=1.0 * m * (z_c - z_f) / 2.0, ha=0.6, hf=0.8, ks=0.5,
                  tb=0.15, tc=0.15, rim=1.6, ha_c=0.6, hf_c=0.8, rho_a=0.62, rho_f=0.62,
                  gamma=math.radians(11.8))


@dataclass(frozen=True)
class Numerics:
    """Resolutions of the analysis (grids bracket exact roots; they are not the answer's precision)."""

    n_pose: int = 361                 # poses over [-90, 90] deg bracketing the contact curves' ends
    n_flank: int = 161                # flank points u at which contacts are reported
    n_gap_flank: int = 241            # FS flank samples for the gaps against the conjugate CS (the fitted: exact)
    n_gap_pose: int = 121             # poses over [-90, 90] deg for the least gap, refined between
    contact_tolerance: float = 1e-3   # mm: a secondary contact this close to the conjugate CS touches it; a
                                      # gap this far above the contact basin's least is a wall (MODEL.md §7)
    working_zone: float = math.radians(20.0)   # rad: the tooth pairs at phi_j <= this share the load (MODEL.md §7)
