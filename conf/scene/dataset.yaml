# scene=dataset: exactly the dataset's scene, nothing changed (for captures whose manifest
# describes everything, e.g. a source texture at its own resolution):
#   airr-fit scene=dataset data.root=DIR
# Schema: airr/fit/config.py (SceneOverrides); fields left null keep the dataset's values.
defaults:
  - scene_schema
  - _self_
