analysis: {cs_profile: given}
