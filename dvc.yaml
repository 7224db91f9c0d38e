# One DVC stage per pipeline stage; each calls the stage's Prefect flow through the psag CLI, so
# `dvc repro` and `psag batch` do the same work and share the per-video cache (.prefect/results).
# Outputs persist: DVC would otherwise delete every video before re-running the stage, and the
# per-video cache could not skip the unchanged ones.
stages:
  corpus:
    cmd: .venv/bin/psag run corpus --profile ${profile}
    deps:
      - psag/corpus
      - psag/sim
      - psag/contracts
      - psag/config.py
      - psag/cli.py
      # the flow code this stage runs (not all of flows/, whose other stages' files would re-run it)
      - flows/__init__.py
      - flows/prefect_env.py
      - flows/hashing.py
      - flows/cached.py
      - flows/records.py
      - flows/stage_io.py
      - flows/batch.py
      - flows/corpus.py
    params:
      - profile
      - corpus
      - profiles.ci.corpus
      - profiles.default.corpus
      - profiles.paper.corpus
    outs:
      - data/corpus:
          persist: true
    metrics:
      - reports/metrics/corpus.json:
          cache: false
    plots:
      - reports/corpus:
          cache: false
          persist: true
  shapes:
    # helper stage of graph: procedural shape library + PointNet++-style encoder (data/shapes)
    cmd: .venv/bin/python -m flows.shapes --profile ${profile}
    deps:
      - psag/shapes
      - psag/determinism.py
      - psag/graph/config.py
      - psag/corpus/objects.py
      - psag/corpus/meshes.py
      - psag/corpus/scenes
      - flows/shapes.py
    params:
      - profile
      - graph.library
      - graph.encoder
      - graph.shapes_dir
      - corpus.videos
      - profiles.ci.graph
      - profiles.default.graph
      - profiles.paper.graph
    outs:
      - data/shapes:
          persist: true
    metrics:
      - reports/metrics/shapes.json:
          cache: false
  graph:
    cmd: .venv/bin/psag run graph --profile ${profile}
    deps:
      - data/corpus
      - data/shapes
      - data/perceive   # read when graph.source is depth (the per-video cache keys only the source in force)
      - data/depth
      - psag/graph
      - psag/shapes
      - psag/contracts
      - psag/config.py
      - psag/determinism.py
      - psag/cli.py
      - flows/__init__.py
      - flows/prefect_env.py
      - flows/hashing.py
      - flows/cached.py
      - flows/records.py
      - flows/stage_io.py
      - flows/batch.py
      - flows/graph.py
      - flows/shapes.py
    params:
      - profile
      - graph
      - profiles.ci.graph
      - profiles.default.graph
      - profiles.paper.graph
    outs:
      - data/graph:          # graph.source (depth): the PSAG the later stages read
          persist: true
      - data/graph_gt:       # graph.compare_source (gt): the same from ground-truth perception
          persist: true
    metrics:
      - reports/metrics/graph.json:
          cache: false
    plots:
      - reports/graph:
          cache: false
          persist: true
  perceive:
    # per video: backend depth + detections, DIS flow, tracks (data/perceive); metrics against the corpus ground truth
    cmd: .venv/bin/psag run perceive --profile ${profile}
    deps:
      - data/corpus
      - psag/perception
      - psag/contracts
      - psag/config.py
      - psag/determinism.py
      - psag/cli.py
      - flows/__init__.py
      - flows/prefect_env.py
      - flows/hashing.py
      - flows/cached.py
      - flows/records.py
      - flows/stage_io.py
      - flows/batch.py
      - flows/perceive.py
    params:
      - profile
      - perceive
      - corpus.videos
      - profiles.ci.perceive
      - profiles.default.perceive
      - profiles.paper.perceive
    outs:
      - data/perceive:
          persist: true
    metrics:
      - reports/metrics/perceive.json:
          cache: false
    plots:
      - reports/perceive:
          cache: false
          persist: true
  depth:
    # Consistent Video Depth Estimation per video (data/depth): depth before/after, temporal consistency, poses
    cmd: .venv/bin/psag run depth --profile ${profile}
    deps:
      - data/perceive
      - data/corpus
      - psag/depth
      - psag/perception
      - psag/contracts
      - psag/config.py
      - psag/determinism.py
      - psag/cli.py
      - flows/__init__.py
      - flows/prefect_env.py
      - flows/hashing.py
      - flows/cached.py
      - flows/records.py
      - flows/stage_io.py
      - flows/batch.py
      - flows/depth.py
    params:
      - profile
      - depth
      - corpus.videos
      - profiles.ci.depth
      - profiles.default.depth
      - profiles.paper.depth
    outs:
      - data/depth:
          persist: true
    metrics:
      - reports/metrics/depth.json:
          cache: false
    plots:
      - reports/depth:
          cache: false
          persist: true
