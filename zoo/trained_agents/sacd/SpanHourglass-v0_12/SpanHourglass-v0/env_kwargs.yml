rewards:
  closer: 0.0
  closer_per_width: 0.4
  success_per_block: -0.15
