"""Files and figures: the results of OUTPUTS.md, matplotlib figures, DXF export."""
