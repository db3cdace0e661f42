# The bundled dataset data/synthetic (root: null). Another folder: airr-fit data.root=DIR.
defaults:
  - data_schema
root: null
inline: null
