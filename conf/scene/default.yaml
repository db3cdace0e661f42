# scene=default: the dataset's own scene (the manifest's `scene`, or data.inline.scene), with
# only the changes written here. Schema: airr/fit/config.py (SceneOverrides): every field of
# airr.scene.SceneConfig that describes the scene (geometry, source, beam splitter,
# the sheet's fixed alpha/eta/lattice), null = the dataset's. A misspelt key is a one-line error.
# Change one field from the command line: airr-fit scene.source_texture_resolution=2048
#   distance, angle, image size: each capture's own; resolution/spp/seed: render.*;
#   K and the model's terms (k_lobes, stray_paths, ...): model.* (conf/model).
defaults:
  - scene_schema
  - _self_

source_texture_resolution: 4096   # the texel of airr-synth's captures (0.03 mm over 120 mm)
