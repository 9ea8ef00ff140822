"""The drivers that solve the model, one module a stage of the pipeline (`batch`): the batch's designs and
their gathers (`grid`), contact pieces and zones (`conjugate`), contacts (`contacts`), CS profiles
(`profiles`), gaps (`gaps`), backlash, least gap and margin (`backlash`), an Analysis's parts (`parts`) -
for many designs at once (`batch`) and for one (`analysis`: a batch of one)."""
