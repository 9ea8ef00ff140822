flexspline:
  rho_a: "[/red]"
