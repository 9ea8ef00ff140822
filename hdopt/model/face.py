"""The face width of a cup flexspline: its sections along the tooth (MODEL.md §12). Lengths in mm.

Section k sits at z_k from the design section (positive toward the open end), the sections evenly spaced
over the face, both edges included. Coning: the wave generator deflects section k by
w0_k = w0 (L + z_k) / L, L the diaphragm's distance from the design section (None: no coning): the
section's Design keeps the design section's w0 and carries the ratio (`Design.w0_scale`), so that its
parameters are the design section's and two more (w0_scale, fs_shift). The taper
kappa (mm per mm) moves section k's flexspline tooth by -kappa z_k along y1 (`Design.fs_shift`). The rest
of the gear set, and the one prismatic circular spline, are the design section's.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .design import Design

SECTION_FIELDS = ("w0_scale", "fs_shift")     # the Design fields a section sets (`Face.sections`), no config key's


@dataclass(frozen=True)
class Face:
    """The face: width b, n sections, the design section's distance from the diaphragm-side edge, the
    diaphragm's distance L from the design section (None: no coning) and the taper kappa (mm per mm)."""

    width: float
    n: int
    design_section: float
    L: float | None = None
    taper: float = 0.0

    @property
    def z(self) -> np.ndarray:
        """The sections' axial positions z_k from the design section, diaphragm side first (n,)."""
        return np.linspace(0.0, self.width, self.n) - self.design_section

    def design_index(self) -> int | None:
        """The section at the design section (z = 0 exactly: the design section itself), None where no section
        sits there."""
        at = np.nonzero(self.z == 0.0)[0]
        return int(at[0]) if at.size else None

    def scales(self) -> np.ndarray:
        """Each section's deflection over the design section's, (L + z_k) / L (L None: 1), (n,): exactly 1 at
        the design section."""
        if self.L is None:
            return np.ones(self.n)
        return 1.0 + self.z / self.L

    def w0(self, w0: float) -> np.ndarray:
        """Each section's radial deformation w0_k = w0 (L + z_k) / L (L None: w0), (n,)."""
        return w0 * self.scales()

    def shifts(self) -> np.ndarray:
        """Each section's rigid shift of the flexspline tooth along -y1, kappa z_k (n,)."""
        return self.taper * self.z

    def sections(self, d: Design, circles=None) -> list[Design]:
        """The design of each section: design d (the design section's) with its deflection's scale (w0_k / w0)
        and the tooth's shift; with circles (K1x, K1y, R1, K2x, K2y, R2), each meshing with them as its
        given CS (the one fixed CS of MODEL.md §12)."""
        if circles is not None:
            d = replace(d, given_cs=tuple(float(v) for v in circles))
        return [replace(d, w0_scale=float(k), fs_shift=float(s), taper=self.taper)
                for k, s in zip(self.scales(), self.shifts())]
