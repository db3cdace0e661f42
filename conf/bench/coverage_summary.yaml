# bench=coverage_summary: reads the rows of bench=coverage (<out>/coverage_rows/*.csv) and
# writes coverage_rows.csv, coverage_summary.csv (bias, RMS error / CRB, 90 % coverage,
# identified-but-outside, per truth and overall) and coverage.png (airr.bench.coverage).
#   python -m airr.bench bench=coverage_summary out=outputs/coverage
mode: coverage
sweep: false
scenes: []
variants: []
stability:
  enabled: false
coverage:
  enabled: false
  summary: true
