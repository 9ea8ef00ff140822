flexspline: {flank_offset_um: 5000}
