"""The model's closed forms and its data (MODEL.md §1-§7): the design, the wave generator, the
flexspline tooth, the contact condition, the circular spline profiles, the exact gap. Any array namespace
where a formula is also a CasADi graph; no control flow over poses or designs."""
