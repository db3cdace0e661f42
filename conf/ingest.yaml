# airr-ingest: camera files + captures.yaml -> a dataset (airr/data/manifest.py format).
#
#   airr-ingest in=photos out=datasets/session1
#   python -m airr.ingest in=data/real/uec-2024-09-06/inputs out=/tmp/real overwrite=true
#
# The schema is airr.ingest.IngestConfig (registered as ingest_schema): unknown keys and wrong
# types are refused. captures.yaml's schema: docs/real-captures.md.
defaults:
  - ingest_schema
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none
  - _self_

in: ???            # folder with captures.yaml and the camera files it names
out: ???           # the dataset folder to write (atomically; must be new or empty)
overwrite: false   # replace an existing dataset at out
roi_size_px: 128   # side of each edge ROI (px) = the dataset's scene.resolution

hydra:
  run:
    dir: .
  output_subdir: null
  job:
    chdir: false
