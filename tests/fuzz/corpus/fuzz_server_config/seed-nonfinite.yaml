status_interval_s: .nan
input:
  max_gap_s: -.inf
