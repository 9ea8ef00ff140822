circular:
  profile: given
