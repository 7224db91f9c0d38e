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
      - flows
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
