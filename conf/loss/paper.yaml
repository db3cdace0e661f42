# @package _global_
# The paper's losses: stage 1 Eq. 6 at the shortest distance + stages.joint.slope_weight x Eq. 7,
# stage 2 Eq. 6 (airr-fit loss=paper). The intervals still come from the chi^2 of the curves.
fit:
  loss: paper
