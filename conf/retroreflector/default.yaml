# Initial values of the fitted parameters: the middle of the range of sheets we expect.
defaults:
  - retroreflector_schema
a: 1000.0     # diffraction lobe parameter (1/rad)
c_mm: 0.4     # corner size (mm)
mu: 0.7       # retroreflectance
