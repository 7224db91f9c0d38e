# One DVC stage per registered stage (psag/stages.py); each runs the generic stage flow through the
# psag CLI, so `dvc repro` and `psag batch` do the same work and share the per-item cache
# (.prefect/results). The code deps are the files of the stage's cache key (scripts/dvc_deps.py).
# Outputs persist: DVC would otherwise delete every video before re-running the stage, and the
# per-video cache could not skip the unchanged ones.
stages:
  corpus:
    cmd: .venv/bin/psag run corpus --profile ${profile}
    deps:
      - psag/corpus/scenes   # the scene specs (data: each video's spec is among its cache inputs)
      - videos               # the users' videos (psag ingest): each one's files are its cache inputs
      # code: the import closure of the stage (scripts/dvc_deps.py)
      - flows/__init__.py
      - flows/cached.py
      - flows/engine.py
      - flows/hashing.py
      - flows/prefect_env.py
      - flows/records.py
      - flows/server.py
      - flows/stage_flow.py
      - psag/__init__.py
      - psag/closure.py
      - psag/config.py
      - psag/contracts/__init__.py
      - psag/contracts/atomic.py
      - psag/contracts/errors.py
      - psag/contracts/frames.py
      - psag/contracts/psag_tables.py
      - psag/contracts/tables.py
      - psag/corpus/__init__.py
      - psag/corpus/calibration.py
      - psag/corpus/camera.py
      - psag/corpus/config.py
      - psag/corpus/contact_sheet.py
      - psag/corpus/demo.py
      - psag/corpus/errors.py
      - psag/corpus/groundtruth.py
      - psag/corpus/hand.py
      - psag/corpus/io.py
      - psag/corpus/meshes.py
      - psag/corpus/objects.py
      - psag/corpus/prompt.py
      - psag/corpus/reader.py
      - psag/corpus/render.py
      - psag/corpus/scene.py
      - psag/corpus/scripts.py
      - psag/corpus/stage.py
      - psag/corpus/success.py
      - psag/corpus/user.py
      - psag/corpus/videofile.py
      - psag/corpus/world.py
      - psag/geometry.py
      - psag/sim/__init__.py
      - psag/sim/adjoints.py
      - psag/sim/diagnostics.py
      - psag/sim/init.py
      - psag/sim/kernels.py
      - psag/sim/materials.py
      - psag/sim/observables.py
      - psag/sim/p2g.py
      - psag/sim/scene.py
      - psag/sim/shapes.py
      - psag/sim/simulator.py
      - psag/sim/sizing.py
      - psag/sim/state.py
      - psag/stage.py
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
          persist: true     # a failed run must not delete the last good metrics
    plots:
      - reports/corpus:
          cache: false
          persist: true
  shapes:
    # helper stage of graph: procedural shape library + PointNet++-style encoder (data/shapes)
    cmd: .venv/bin/psag run shapes --profile ${profile}
    deps:
      - psag/corpus/scenes
      # code: the import closure of the stage (scripts/dvc_deps.py)
      - flows/__init__.py
      - flows/cached.py
      - flows/engine.py
      - flows/hashing.py
      - flows/prefect_env.py
      - flows/records.py
      - flows/server.py
      - flows/stage_flow.py
      - psag/__init__.py
      - psag/closure.py
      - psag/config.py
      - psag/contracts/__init__.py
      - psag/contracts/atomic.py
      - psag/contracts/errors.py
      - psag/contracts/frames.py
      - psag/contracts/psag_tables.py
      - psag/contracts/tables.py
      - psag/corpus/__init__.py
      - psag/corpus/config.py
      - psag/corpus/errors.py
      - psag/corpus/meshes.py
      - psag/corpus/objects.py
      - psag/corpus/prompt.py
      - psag/corpus/scene.py
      - psag/determinism.py
      - psag/geometry.py
      - psag/shapes/__init__.py
      - psag/shapes/config.py
      - psag/shapes/encoder.py
      - psag/shapes/library.py
      - psag/shapes/novelty.py
      - psag/shapes/stage.py
      - psag/shapes/train.py
      - psag/shapes/views.py
      - psag/stage.py
    params:
      - profile
      - shapes
      - profiles.ci.shapes
      - profiles.default.shapes
      - profiles.paper.shapes
    outs:
      - data/shapes:
          persist: true
    metrics:
      - reports/metrics/shapes.json:
          cache: false
          persist: true     # a failed run must not delete the last good metrics
  graph:
    cmd: .venv/bin/psag run graph --profile ${profile}
    deps:
      - data/corpus
      - data/shapes
      - data/perceive   # read when graph.source is depth (the per-video cache keys only the source in force)
      - data/depth
      - psag/corpus/scenes   # evaluation and the library's near-copy check: the video's scene
      # code: the import closure of the stage (scripts/dvc_deps.py)
      - flows/__init__.py
      - flows/cached.py
      - flows/engine.py
      - flows/hashing.py
      - flows/prefect_env.py
      - flows/records.py
      - flows/server.py
      - flows/stage_flow.py
      - psag/__init__.py
      - psag/closure.py
      - psag/config.py
      - psag/contracts/__init__.py
      - psag/contracts/atomic.py
      - psag/contracts/errors.py
      - psag/contracts/frames.py
      - psag/contracts/psag_tables.py
      - psag/contracts/tables.py
      - psag/corpus/__init__.py
      - psag/corpus/calibration.py
      - psag/corpus/config.py
      - psag/corpus/errors.py
      - psag/corpus/meshes.py
      - psag/corpus/objects.py
      - psag/corpus/prompt.py
      - psag/corpus/reader.py
      - psag/corpus/scene.py
      - psag/corpus/videofile.py
      - psag/depth/__init__.py
      - psag/depth/reader.py
      - psag/determinism.py
      - psag/evaluation.py
      - psag/geometry.py
      - psag/graph/__init__.py
      - psag/graph/anchor.py
      - psag/graph/build.py
      - psag/graph/clean.py
      - psag/graph/config.py
      - psag/graph/contacts.py
      - psag/graph/errors.py
      - psag/graph/figures.py
      - psag/graph/fit.py
      - psag/graph/hierarchy.py
      - psag/graph/metrics.py
      - psag/graph/physical.py
      - psag/graph/points.py
      - psag/graph/retrieval.py
      - psag/graph/stage.py
      - psag/graph/subtasks.py
      - psag/graph/symmetry.py
      - psag/graph/tables.py
      - psag/graph/tracks.py
      - psag/perception/__init__.py
      - psag/perception/contracts.py
      - psag/perception/errors.py
      - psag/perception/reader.py
      - psag/shapes/__init__.py
      - psag/shapes/config.py
      - psag/shapes/encoder.py
      - psag/shapes/library.py
      - psag/shapes/novelty.py
      - psag/shapes/train.py
      - psag/shapes/views.py
      - psag/stage.py
    params:
      - profile
      - graph
      - shapes.dir           # where it reads the library
      - corpus.videos
      - profiles.ci.shapes.dir
      - profiles.default.shapes
      - profiles.paper.shapes.dir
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
          persist: true     # a failed run must not delete the last good metrics
    plots:
      - reports/graph:
          cache: false
          persist: true
  vision:
    # helper stage of perceive: randomised training scenes + depth and instance U-Nets (data/vision)
    cmd: .venv/bin/psag run vision --profile ${profile}
    deps:
      - psag/corpus/scenes
      # code: the import closure of the stage (scripts/dvc_deps.py)
      - flows/__init__.py
      - flows/cached.py
      - flows/engine.py
      - flows/hashing.py
      - flows/prefect_env.py
      - flows/records.py
      - flows/server.py
      - flows/stage_flow.py
      - psag/__init__.py
      - psag/closure.py
      - psag/config.py
      - psag/contracts/__init__.py
      - psag/contracts/atomic.py
      - psag/contracts/errors.py
      - psag/contracts/frames.py
      - psag/contracts/psag_tables.py
      - psag/contracts/tables.py
      - psag/corpus/__init__.py
      - psag/corpus/calibration.py
      - psag/corpus/camera.py
      - psag/corpus/config.py
      - psag/corpus/errors.py
      - psag/corpus/hand.py
      - psag/corpus/meshes.py
      - psag/corpus/objects.py
      - psag/corpus/prompt.py
      - psag/corpus/reader.py
      - psag/corpus/render.py
      - psag/corpus/scene.py
      - psag/corpus/videofile.py
      - psag/determinism.py
      - psag/geometry.py
      - psag/stage.py
      - psag/vision/__init__.py
      - psag/vision/config.py
      - psag/vision/dataset.py
      - psag/vision/figures.py
      - psag/vision/fit.py
      - psag/vision/infer.py
      - psag/vision/layout.py
      - psag/vision/metrics.py
      - psag/vision/nets.py
      - psag/vision/stage.py
      - psag/vision/train.py
    params:
      - profile
      - vision
      - corpus.videos
      - profiles.ci.vision
      - profiles.default.vision
      - profiles.paper.vision
    outs:
      - data/vision:
          persist: true
    metrics:
      - reports/metrics/vision.json:
          cache: false
          persist: true     # a failed run must not delete the last good metrics
  perceive:
    # per video: backend depth + detections, DIS flow, tracks (data/perceive); metrics against the corpus ground truth where there is one
    cmd: .venv/bin/psag run perceive --profile ${profile}
    deps:
      - data/corpus
      # code: the import closure of the stage (scripts/dvc_deps.py)
      - flows/__init__.py
      - flows/cached.py
      - flows/engine.py
      - flows/hashing.py
      - flows/prefect_env.py
      - flows/records.py
      - flows/server.py
      - flows/stage_flow.py
      - psag/__init__.py
      - psag/closure.py
      - psag/config.py
      - psag/contracts/__init__.py
      - psag/contracts/atomic.py
      - psag/contracts/errors.py
      - psag/contracts/frames.py
      - psag/contracts/psag_tables.py
      - psag/contracts/tables.py
      - psag/corpus/__init__.py
      - psag/corpus/calibration.py
      - psag/corpus/config.py
      - psag/corpus/errors.py
      - psag/corpus/prompt.py
      - psag/corpus/reader.py
      - psag/corpus/videofile.py
      - psag/determinism.py
      - psag/evaluation.py
      - psag/geometry.py
      - psag/perception/__init__.py
      - psag/perception/backends/__init__.py
      - psag/perception/backends/base.py
      - psag/perception/backends/learned.py
      - psag/perception/backends/models.py
      - psag/perception/backends/oracle.py
      - psag/perception/config.py
      - psag/perception/contracts.py
      - psag/perception/error_model.py
      - psag/perception/errors.py
      - psag/perception/evaluate.py
      - psag/perception/figures.py
      - psag/perception/flow.py
      - psag/perception/geometry.py
      - psag/perception/groundtruth.py
      - psag/perception/gtflow.py
      - psag/perception/items.py
      - psag/perception/metrics.py
      - psag/perception/stage.py
      - psag/perception/tracker.py
      - psag/perception/video.py
      - psag/stage.py
      - psag/vision/__init__.py
      - psag/vision/config.py
      - psag/vision/infer.py
      - psag/vision/nets.py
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
          persist: true     # a failed run must not delete the last good metrics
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
      # code: the import closure of the stage (scripts/dvc_deps.py)
      - flows/__init__.py
      - flows/cached.py
      - flows/engine.py
      - flows/hashing.py
      - flows/prefect_env.py
      - flows/records.py
      - flows/server.py
      - flows/stage_flow.py
      - psag/__init__.py
      - psag/closure.py
      - psag/config.py
      - psag/contracts/__init__.py
      - psag/contracts/atomic.py
      - psag/contracts/errors.py
      - psag/contracts/frames.py
      - psag/contracts/psag_tables.py
      - psag/contracts/tables.py
      - psag/corpus/__init__.py
      - psag/corpus/calibration.py
      - psag/corpus/config.py
      - psag/corpus/errors.py
      - psag/corpus/prompt.py
      - psag/corpus/reader.py
      - psag/corpus/videofile.py
      - psag/depth/__init__.py
      - psag/depth/camera.py
      - psag/depth/config.py
      - psag/depth/correction.py
      - psag/depth/evaluate.py
      - psag/depth/figures.py
      - psag/depth/finetune.py
      - psag/depth/losses.py
      - psag/depth/optimize.py
      - psag/depth/pairs.py
      - psag/depth/poses.py
      - psag/depth/result.py
      - psag/depth/stage.py
      - psag/determinism.py
      - psag/evaluation.py
      - psag/geometry.py
      - psag/perception/__init__.py
      - psag/perception/backends/__init__.py
      - psag/perception/backends/base.py
      - psag/perception/backends/learned.py
      - psag/perception/backends/models.py
      - psag/perception/backends/oracle.py
      - psag/perception/config.py
      - psag/perception/contracts.py
      - psag/perception/error_model.py
      - psag/perception/errors.py
      - psag/perception/evaluate.py
      - psag/perception/figures.py
      - psag/perception/flow.py
      - psag/perception/geometry.py
      - psag/perception/groundtruth.py
      - psag/perception/gtflow.py
      - psag/perception/items.py
      - psag/perception/metrics.py
      - psag/perception/reader.py
      - psag/stage.py
      - psag/vision/__init__.py
      - psag/vision/config.py
      - psag/vision/infer.py
      - psag/vision/nets.py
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
          persist: true     # a failed run must not delete the last good metrics
    plots:
      - reports/depth:
          cache: false
          persist: true
  ground:
    # per video: the twin of its PSAG, Eq. 1 per subtask (Adam on the actuated nodes' twists), the augmented
    # PSAG with forces on the edges; evaluation against the corpus's recorded wrench and by replay in its scene
    cmd: .venv/bin/psag run ground --profile ${profile}
    deps:
      - data/graph
      - data/graph_gt        # read when ground.sources holds graph_gt
      - data/shapes
      - data/corpus          # evaluation only: meta.json, wrench.parquet, nodes.parquet
      - psag/corpus/scenes   # evaluation only: the replay's scene
      # code: the import closure of the stage (scripts/dvc_deps.py)
      - flows/__init__.py
      - flows/cached.py
      - flows/engine.py
      - flows/hashing.py
      - flows/prefect_env.py
      - flows/records.py
      - flows/server.py
      - flows/stage_flow.py
      - psag/__init__.py
      - psag/closure.py
      - psag/config.py
      - psag/contracts/__init__.py
      - psag/contracts/atomic.py
      - psag/contracts/errors.py
      - psag/contracts/frames.py
      - psag/contracts/psag_tables.py
      - psag/contracts/tables.py
      - psag/corpus/__init__.py
      - psag/corpus/calibration.py
      - psag/corpus/camera.py
      - psag/corpus/config.py
      - psag/corpus/demo.py
      - psag/corpus/errors.py
      - psag/corpus/groundtruth.py
      - psag/corpus/hand.py
      - psag/corpus/io.py
      - psag/corpus/meshes.py
      - psag/corpus/objects.py
      - psag/corpus/prompt.py
      - psag/corpus/reader.py
      - psag/corpus/render.py
      - psag/corpus/scene.py
      - psag/corpus/scripts.py
      - psag/corpus/success.py
      - psag/corpus/videofile.py
      - psag/corpus/world.py
      - psag/depth/__init__.py
      - psag/depth/reader.py
      - psag/determinism.py
      - psag/evaluation.py
      - psag/geometry.py
      - psag/graph/__init__.py
      - psag/graph/anchor.py
      - psag/graph/clean.py
      - psag/graph/errors.py
      - psag/graph/points.py
      - psag/graph/reader.py
      - psag/graph/tracks.py
      - psag/ground/__init__.py
      - psag/ground/actions.py
      - psag/ground/augment.py
      - psag/ground/config.py
      - psag/ground/errors.py
      - psag/ground/evaluate.py
      - psag/ground/figures.py
      - psag/ground/losses.py
      - psag/ground/metrics.py
      - psag/ground/optimize.py
      - psag/ground/pipeline.py
      - psag/ground/reference.py
      - psag/ground/stage.py
      - psag/ground/tables.py
      - psag/ground/twin.py
      - psag/perception/__init__.py
      - psag/perception/contracts.py
      - psag/perception/errors.py
      - psag/perception/reader.py
      - psag/shapes/__init__.py
      - psag/shapes/config.py
      - psag/shapes/library.py
      - psag/sim/__init__.py
      - psag/sim/adjoints.py
      - psag/sim/diagnostics.py
      - psag/sim/init.py
      - psag/sim/kernels.py
      - psag/sim/materials.py
      - psag/sim/observables.py
      - psag/sim/p2g.py
      - psag/sim/scene.py
      - psag/sim/shapes.py
      - psag/sim/simulator.py
      - psag/sim/sizing.py
      - psag/sim/state.py
      - psag/stage.py
    params:
      - profile
      - ground
      - profiles.ci.ground
      - profiles.default.ground
      - profiles.paper.ground
    outs:
      - data/ground:         # the grounded PSAG of data/graph
          persist: true
      - data/ground_gt:      # of data/graph_gt (ground.sources)
          persist: true
    metrics:
      - reports/metrics/ground.json:
          cache: false
          persist: true     # a failed run must not delete the last good metrics
    plots:
      - reports/ground:
          cache: false
          persist: true
  transfer:
    # PSAG-to-real transfer on the ten test scenes (data/transfer/<scene>): the robot cell's view, calibration,
    # fitted objects, the retargeted and transferred PSAG, the robot program
    cmd: .venv/bin/psag run transfer --profile ${profile}
    deps:
      - data/graph      # transfer.psag_source: graph (default until data/ground is produced), ground, graph_gt (ci)
      - data/graph_gt
      - data/shapes
      - psag/corpus/scenes/test
      # code: the import closure of the stage (scripts/dvc_deps.py)
      - flows/__init__.py
      - flows/cached.py
      - flows/engine.py
      - flows/hashing.py
      - flows/prefect_env.py
      - flows/records.py
      - flows/server.py
      - flows/stage_flow.py
      - psag/__init__.py
      - psag/closure.py
      - psag/config.py
      - psag/contracts/__init__.py
      - psag/contracts/atomic.py
      - psag/contracts/errors.py
      - psag/contracts/frames.py
      - psag/contracts/psag_tables.py
      - psag/contracts/tables.py
      - psag/corpus/__init__.py
      - psag/corpus/calibration.py
      - psag/corpus/camera.py
      - psag/corpus/cell.py
      - psag/corpus/config.py
      - psag/corpus/demo.py
      - psag/corpus/errors.py
      - psag/corpus/groundtruth.py
      - psag/corpus/hand.py
      - psag/corpus/io.py
      - psag/corpus/meshes.py
      - psag/corpus/objects.py
      - psag/corpus/prompt.py
      - psag/corpus/reader.py
      - psag/corpus/render.py
      - psag/corpus/scene.py
      - psag/corpus/scripts.py
      - psag/corpus/success.py
      - psag/corpus/videofile.py
      - psag/corpus/world.py
      - psag/depth/__init__.py
      - psag/depth/reader.py
      - psag/determinism.py
      - psag/evaluation.py
      - psag/geometry.py
      - psag/graph/__init__.py
      - psag/graph/anchor.py
      - psag/graph/build.py
      - psag/graph/clean.py
      - psag/graph/config.py
      - psag/graph/contacts.py
      - psag/graph/errors.py
      - psag/graph/fit.py
      - psag/graph/hierarchy.py
      - psag/graph/points.py
      - psag/graph/reader.py
      - psag/graph/retrieval.py
      - psag/graph/subtasks.py
      - psag/graph/symmetry.py
      - psag/graph/tracks.py
      - psag/ground/__init__.py
      - psag/ground/actions.py
      - psag/ground/augment.py
      - psag/ground/config.py
      - psag/ground/errors.py
      - psag/ground/evaluate.py
      - psag/ground/figures.py
      - psag/ground/losses.py
      - psag/ground/metrics.py
      - psag/ground/optimize.py
      - psag/ground/pipeline.py
      - psag/ground/reference.py
      - psag/ground/stage.py
      - psag/ground/tables.py
      - psag/ground/twin.py
      - psag/perception/__init__.py
      - psag/perception/contracts.py
      - psag/perception/errors.py
      - psag/perception/reader.py
      - psag/robot/__init__.py
      - psag/robot/config.py
      - psag/robot/geometry.py
      - psag/robot/ik.py
      - psag/robot/panda.py
      - psag/robot/scenario.py
      - psag/robot/station.py
      - psag/shapes/__init__.py
      - psag/shapes/config.py
      - psag/shapes/encoder.py
      - psag/shapes/library.py
      - psag/shapes/novelty.py
      - psag/shapes/train.py
      - psag/shapes/views.py
      - psag/sim/__init__.py
      - psag/sim/adjoints.py
      - psag/sim/diagnostics.py
      - psag/sim/init.py
      - psag/sim/kernels.py
      - psag/sim/materials.py
      - psag/sim/observables.py
      - psag/sim/p2g.py
      - psag/sim/scene.py
      - psag/sim/shapes.py
      - psag/sim/simulator.py
      - psag/sim/sizing.py
      - psag/sim/state.py
      - psag/stage.py
      - psag/transfer/__init__.py
      - psag/transfer/calibration.py
      - psag/transfer/config.py
      - psag/transfer/errors.py
      - psag/transfer/evaluate.py
      - psag/transfer/figures.py
      - psag/transfer/metrics.py
      - psag/transfer/nunocs.py
      - psag/transfer/program.py
      - psag/transfer/reoptimise.py
      - psag/transfer/retarget.py
      - psag/transfer/run.py
      - psag/transfer/scene_model.py
      - psag/transfer/stage.py
      - psag/transfer/touch.py
      - psag/transfer/transferred.py
    params:
      - profile
      - transfer
      - profiles.ci.transfer
      - profiles.default.transfer
      - profiles.paper.transfer
    outs:
      - data/transfer:
          persist: true
    metrics:
      - reports/metrics/transfer.json:
          cache: false
          persist: true     # a failed run must not delete the last good metrics
    plots:
      - reports/transfer:
          cache: false
          persist: true
  execute:
    # every method's program on the trials of the test scenes (data/execute/<trial>/<method>): the Drake
    # dual-arm station co-simulated with the scene's own MPM world; the trial's perception once per trial
    cmd: .venv/bin/psag run execute --profile ${profile}
    deps:
      - data/ground      # execute.psag_source: the demonstration's grounded PSAG
      - data/graph       # the ungrounded PSAG of the same video (the baselines)
      - data/shapes
      - psag/corpus/scenes/test
      # code: the import closure of the stage (scripts/dvc_deps.py)
      - flows/__init__.py
      - flows/cached.py
      - flows/engine.py
      - flows/hashing.py
      - flows/prefect_env.py
      - flows/records.py
      - flows/server.py
      - flows/stage_flow.py
      - psag/__init__.py
      - psag/closure.py
      - psag/config.py
      - psag/contracts/__init__.py
      - psag/contracts/atomic.py
      - psag/contracts/errors.py
      - psag/contracts/frames.py
      - psag/contracts/psag_tables.py
      - psag/contracts/tables.py
      - psag/corpus/__init__.py
      - psag/corpus/calibration.py
      - psag/corpus/camera.py
      - psag/corpus/cell.py
      - psag/corpus/config.py
      - psag/corpus/demo.py
      - psag/corpus/errors.py
      - psag/corpus/groundtruth.py
      - psag/corpus/hand.py
      - psag/corpus/io.py
      - psag/corpus/meshes.py
      - psag/corpus/objects.py
      - psag/corpus/prompt.py
      - psag/corpus/reader.py
      - psag/corpus/render.py
      - psag/corpus/scene.py
      - psag/corpus/scripts.py
      - psag/corpus/success.py
      - psag/corpus/videofile.py
      - psag/corpus/world.py
      - psag/depth/__init__.py
      - psag/depth/reader.py
      - psag/determinism.py
      - psag/evaluation.py
      - psag/execute/__init__.py
      - psag/execute/config.py
      - psag/execute/figures.py
      - psag/execute/methods/__init__.py
      - psag/execute/methods/common.py
      - psag/execute/methods/irl.py
      - psag/execute/methods/iw.py
      - psag/execute/methods/psag.py
      - psag/execute/methods/tf.py
      - psag/execute/methods/yodo.py
      - psag/execute/metrics.py
      - psag/execute/observe.py
      - psag/execute/perceive.py
      - psag/execute/runner.py
      - psag/execute/stage.py
      - psag/execute/tables.py
      - psag/execute/trials.py
      - psag/execute/world.py
      - psag/geometry.py
      - psag/graph/__init__.py
      - psag/graph/anchor.py
      - psag/graph/build.py
      - psag/graph/clean.py
      - psag/graph/config.py
      - psag/graph/contacts.py
      - psag/graph/errors.py
      - psag/graph/fit.py
      - psag/graph/hierarchy.py
      - psag/graph/points.py
      - psag/graph/reader.py
      - psag/graph/retrieval.py
      - psag/graph/subtasks.py
      - psag/graph/symmetry.py
      - psag/graph/tracks.py
      - psag/ground/__init__.py
      - psag/ground/actions.py
      - psag/ground/augment.py
      - psag/ground/config.py
      - psag/ground/errors.py
      - psag/ground/evaluate.py
      - psag/ground/figures.py
      - psag/ground/losses.py
      - psag/ground/metrics.py
      - psag/ground/optimize.py
      - psag/ground/pipeline.py
      - psag/ground/reference.py
      - psag/ground/stage.py
      - psag/ground/tables.py
      - psag/ground/twin.py
      - psag/perception/__init__.py
      - psag/perception/contracts.py
      - psag/perception/errors.py
      - psag/perception/reader.py
      - psag/robot/__init__.py
      - psag/robot/config.py
      - psag/robot/cosim.py
      - psag/robot/geometry.py
      - psag/robot/hybrid.py
      - psag/robot/ik.py
      - psag/robot/panda.py
      - psag/robot/plan.py
      - psag/robot/rollout.py
      - psag/robot/scenario.py
      - psag/robot/sensor.py
      - psag/robot/station.py
      - psag/shapes/__init__.py
      - psag/shapes/config.py
      - psag/shapes/encoder.py
      - psag/shapes/library.py
      - psag/shapes/novelty.py
      - psag/shapes/train.py
      - psag/shapes/views.py
      - psag/sim/__init__.py
      - psag/sim/adjoints.py
      - psag/sim/diagnostics.py
      - psag/sim/init.py
      - psag/sim/kernels.py
      - psag/sim/materials.py
      - psag/sim/observables.py
      - psag/sim/p2g.py
      - psag/sim/scene.py
      - psag/sim/shapes.py
      - psag/sim/simulator.py
      - psag/sim/sizing.py
      - psag/sim/state.py
      - psag/stage.py
      - psag/transfer/__init__.py
      - psag/transfer/calibration.py
      - psag/transfer/config.py
      - psag/transfer/errors.py
      - psag/transfer/evaluate.py
      - psag/transfer/figures.py
      - psag/transfer/nunocs.py
      - psag/transfer/program.py
      - psag/transfer/reoptimise.py
      - psag/transfer/retarget.py
      - psag/transfer/run.py
      - psag/transfer/scene_model.py
      - psag/transfer/touch.py
      - psag/transfer/transferred.py
    params:
      - profile
      - execute
      - transfer
      - profiles.ci.execute
      - profiles.default.execute
      - profiles.paper.execute
      - profiles.ci.transfer
      - profiles.default.transfer
      - profiles.paper.transfer
    outs:
      - data/execute:
          persist: true
    metrics:
      - reports/metrics/execute.json:
          cache: false
          persist: true     # a failed run must not delete the last good metrics
    plots:
      - reports/execute:
          cache: false
          persist: true
  evaluate:
    # the paper's success checks on every execute trial (data/evaluate/<trial>/verdicts.json) and Table I:
    # success per task x method with 95 % Wilson intervals, the ablations, failures by cause, the paper's table beside
    cmd: .venv/bin/psag run evaluate --profile ${profile}
    deps:
      - data/execute
      # code: the import closure of the stage (scripts/dvc_deps.py)
      - flows/__init__.py
      - flows/cached.py
      - flows/engine.py
      - flows/hashing.py
      - flows/prefect_env.py
      - flows/records.py
      - flows/server.py
      - flows/stage_flow.py
      - psag/__init__.py
      - psag/closure.py
      - psag/config.py
      - psag/contracts/__init__.py
      - psag/contracts/atomic.py
      - psag/contracts/errors.py
      - psag/contracts/frames.py
      - psag/contracts/psag_tables.py
      - psag/contracts/tables.py
      - psag/corpus/__init__.py
      - psag/corpus/calibration.py
      - psag/corpus/camera.py
      - psag/corpus/cell.py
      - psag/corpus/config.py
      - psag/corpus/errors.py
      - psag/corpus/hand.py
      - psag/corpus/meshes.py
      - psag/corpus/objects.py
      - psag/corpus/prompt.py
      - psag/corpus/reader.py
      - psag/corpus/render.py
      - psag/corpus/scene.py
      - psag/corpus/videofile.py
      - psag/corpus/world.py
      - psag/depth/__init__.py
      - psag/depth/reader.py
      - psag/evaluate/__init__.py
      - psag/evaluate/checks.py
      - psag/evaluate/config.py
      - psag/evaluate/figures.py
      - psag/evaluate/metrics.py
      - psag/evaluate/outcome.py
      - psag/evaluate/stage.py
      - psag/evaluate/table.py
      - psag/execute/__init__.py
      - psag/execute/config.py
      - psag/execute/trials.py
      - psag/geometry.py
      - psag/graph/__init__.py
      - psag/graph/anchor.py
      - psag/graph/clean.py
      - psag/graph/errors.py
      - psag/graph/fit.py
      - psag/graph/points.py
      - psag/graph/symmetry.py
      - psag/graph/tracks.py
      - psag/ground/__init__.py
      - psag/ground/config.py
      - psag/perception/__init__.py
      - psag/perception/contracts.py
      - psag/perception/errors.py
      - psag/perception/reader.py
      - psag/robot/__init__.py
      - psag/robot/config.py
      - psag/sim/__init__.py
      - psag/sim/adjoints.py
      - psag/sim/diagnostics.py
      - psag/sim/init.py
      - psag/sim/kernels.py
      - psag/sim/materials.py
      - psag/sim/observables.py
      - psag/sim/p2g.py
      - psag/sim/scene.py
      - psag/sim/shapes.py
      - psag/sim/simulator.py
      - psag/sim/sizing.py
      - psag/sim/state.py
      - psag/stage.py
      - psag/transfer/__init__.py
      - psag/transfer/config.py
      - psag/transfer/errors.py
      - psag/transfer/scene_model.py
    params:
      - profile
      - evaluate
      - execute             # its trials and methods are the items (psag.execute.trials.trials_of)
      - profiles.ci.evaluate
      - profiles.default.evaluate
      - profiles.paper.evaluate
      - profiles.ci.execute
      - profiles.default.execute
      - profiles.paper.execute
    outs:
      - data/evaluate:
          persist: true
      - reports/evaluate/table1.md:
          cache: false
          persist: true
      - reports/evaluate/success.csv:   # the bars' data (dvc.yaml's top-level plot below)
          cache: false
          persist: true
    metrics:
      - reports/metrics/evaluate.json:
          cache: false
          persist: true     # a failed run must not delete the last good metrics
    plots:
      - reports/evaluate/success.png:
          cache: false
          persist: true
      - reports/evaluate/failures.png:
          cache: false
          persist: true
  report:
    # reports/index.html over what the stages above wrote; pictures beside it under reports/ (relative links)
    cmd: .venv/bin/psag run report --profile ${profile}
    deps:
      - reports/metrics/corpus.json
      - reports/metrics/shapes.json
      - reports/metrics/perceive.json
      - reports/metrics/depth.json
      - reports/metrics/graph.json
      - reports/metrics/ground.json
      - reports/metrics/transfer.json
      - reports/metrics/execute.json
      - reports/metrics/evaluate.json
      - reports/corpus
      - reports/perceive
      - reports/depth
      - reports/graph
      - reports/ground
      - reports/transfer
      - reports/execute
      - reports/evaluate/table1.md
      - reports/evaluate/success.png
      - reports/evaluate/failures.png
      - data/ground          # losses.parquet of every grounded video: the loss curves' plot data
      # code: the import closure of the stage (scripts/dvc_deps.py)
      - flows/__init__.py
      - flows/cached.py
      - flows/engine.py
      - flows/hashing.py
      - flows/prefect_env.py
      - flows/records.py
      - flows/server.py
      - flows/stage_flow.py
      - psag/__init__.py
      - psag/closure.py
      - psag/config.py
      - psag/contracts/__init__.py
      - psag/contracts/atomic.py
      - psag/contracts/errors.py
      - psag/contracts/frames.py
      - psag/contracts/psag_tables.py
      - psag/contracts/tables.py
      - psag/ground/__init__.py
      - psag/ground/tables.py
      - psag/report/__init__.py
      - psag/report/browser.py
      - psag/report/config.py
      - psag/report/contents.py
      - psag/report/figures.py
      - psag/report/page.py
      - psag/report/plots.py
      - psag/report/stage.py
      - psag/report/version.py
      - psag/stage.py
    params:
      - profile
      - report
      - corpus.videos        # the page's videos
      - transfer.scenes      # and test scenes
      - graph.source         # which graph pictures it shows
      - graph.compare_source
      - profiles.default.report
    outs:
      - reports/index.html:
          cache: false
          persist: true
      - reports/plots:       # the data of dvc.yaml's top-level plots (loss curves, depth metrics)
          cache: false
          persist: true
      - data/report:         # contents.json: what the page shows
          persist: true
    metrics:
      - reports/metrics/report.json:
          cache: false
          persist: true     # a failed run must not delete the last good metrics
    plots:
      - reports/report:
          cache: false
          persist: true
# `dvc plots show` / `dvc plots diff <rev>`: the pictures that compare parameter versions

plots:
  - success per task and method (evaluate):
      template: bar_horizontal
      x: success_rate
      y:
        reports/evaluate/success.csv: label   # label = "<task> / <method>" (the evaluate stage writes it)
      title: success rate per task and method (Table I)
  - reports/plots/losses:
      x: step
      y: total
      title: Eq. 1 total loss over the Adam steps (ground)
      x_label: step (subtasks one after another)
      y_label: total loss
  - depth AbsRel per video (depth stage):
      template: bar_horizontal
      x: abs_rel_after
      y:
        reports/plots/depth.csv: video
      title: AbsRel after the depth stage
  - depth temporal inconsistency per video (depth stage):
      template: bar_horizontal
      x: temporal_consistency_after
      y:
        reports/plots/depth.csv: video
      title: temporal inconsistency after the depth stage
