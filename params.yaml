# PSAG parameters: one section per stage, loaded into a frozen typed config (psag/config.py).
# `profile` picks an entry of `profiles`, deep-merged over the sections; the `profile` argument
# of load_config or the environment variable PSAG_PROFILE overrides this choice.
profile: default

corpus: {}

profiles:
  ci:
    corpus: {}
  default:
    corpus: {}
  paper:
    corpus: {}
