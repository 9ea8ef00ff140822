optimise:
  constraints: {interference_margin_um: .nan}
