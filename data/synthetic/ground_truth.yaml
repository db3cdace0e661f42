# Ground truth of this dataset (schema of the fit's results.json).
c_mm: 0.5
angles:
- observation_angle_deg: 0.0
  a: 1400.0
  mu: 0.85
- observation_angle_deg: 10.0
  a: 1360.0
  mu: 0.84
- observation_angle_deg: 20.0
  a: 1280.0
  mu: 0.81
- observation_angle_deg: 30.0
  a: 1160.0
  mu: 0.77
- observation_angle_deg: 40.0
  a: 1000.0
  mu: 0.7
