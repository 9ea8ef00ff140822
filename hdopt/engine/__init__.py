"""The drivers that solve the model: contact pieces, contacts, zones, CS profiles, gaps, backlash,
the least gap and the margin - for one design (`analysis`) and for many (`batch`)."""
