# The elastic beam's stress cases (the stiffer material keeps its yield stress).
defaults:
  - elastic_beam
