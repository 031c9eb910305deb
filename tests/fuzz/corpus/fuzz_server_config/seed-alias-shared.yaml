defaults: &in {max_gap_s: 12, rate_burst_s: 2}
input: *in
