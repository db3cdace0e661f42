# The bundled dataset data/synthetic (root: null). Another folder: airr-fit data.root=DIR.
# (Minimal node of the fit's branch; the data package owns conf/data/.)
defaults:
  - data_schema
root: null
inline: null
